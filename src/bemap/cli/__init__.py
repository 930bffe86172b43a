"""The ``bemap`` command line: param, metrics, remesh, register, morph, broadcast, fuse,
batch, demo, example.

Exit codes: 0 success, 1 a mesh, solver or file error (one line, no traceback
unless ``--debug``), 2 a usage error.
"""

from __future__ import annotations

import argparse
import errno
import importlib
import sys
import warnings
from collections.abc import Iterable, Iterator, Mapping
from types import ModuleType
from typing import NoReturn

__all__ = ["build_parser", "describe_failure", "main"]

#: each subcommand: its module in `bemap.cli` and its one-line help. A command's module
#: (and what it needs: numpy, SciPy, the maps) is imported only when that command is
#: parsed, so ``bemap --help`` and ``bemap --version`` import none of them.
COMMANDS = {
    "param": ("_param", "disk map (balanced, conformal or equiareal) of a simply connected "
                        "open mesh"),
    "metrics": ("_metrics", "angle / area distortion, folds and quality of a map, island by "
                            "island for a seamed one (.obj vt, .glb TEXCOORD_0, .ply s,t, .npy, "
                            ".csv)"),
    "remesh": ("_remesh", "remesh a disk-like surface with near-equilateral triangles "
                          "through its disk map"),
    "register": ("_register", "register a source surface onto a target through their disk "
                              "maps and landmarks"),
    "morph": ("_morph", "morph through surfaces registered by landmarks (linear for 2, pchip "
                        "for 3 or more)"),
    "broadcast": ("_broadcast", "Chinese text to a talking-face video (Zhuyin, registered "
                                "mouth shapes, pchip morph)"),
    "fuse": ("_fuse", "fuse a scanned face into a head model (alignment, deformation, "
                      "registration, blend)"),
    "batch": ("_batch", "run param, remesh or register over many meshes on a Dask cluster, "
                        "resumably"),
    "demo": ("_demo", "run bemap on its own face-like relief surface (no data needed)"),
    "example": ("_example", "write example data: the Lion (a mesh file) or bemap's face set "
                            "(a folder)"),
    "blender-addon": ("_blender", "write bemap's Blender add-on (Unwrap to Disk) as a zip to "
                                  "install in Blender"),
}


class _Commands(Mapping[str, ModuleType]):
    """Command name -> its module, imported on first use."""

    def __getitem__(self, name: str) -> ModuleType:
        return importlib.import_module(f"bemap.cli.{COMMANDS[name][0]}")

    def __iter__(self) -> Iterator[str]:
        return iter(COMMANDS)

    def __len__(self) -> int:
        return len(COMMANDS)


SUBCOMMANDS: Mapping[str, ModuleType] = _Commands()


class _Parser(argparse.ArgumentParser):
    """argparse with one-line usage errors: ``PROG: usage error: MESSAGE (see PROG --help)``."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: usage error: {message} (see {self.prog} --help)\n")


def _order_groups(p: argparse.ArgumentParser) -> None:
    """``--help`` in the order a run goes: the input and its repairs, the map, the outputs
    (``-o`` with the outputs where the command has that group, required options first)."""
    from bemap.cli._common import MAP_GROUP, OUTPUTS_GROUP, REPAIRS_GROUP

    rank = {REPAIRS_GROUP: 1, MAP_GROUP: 2, OUTPUTS_GROUP: 3}
    p._action_groups.sort(key=lambda g: rank.get(g.title or "", 0))
    outputs = next((g for g in p._action_groups if g.title == OUTPUTS_GROUP), None)
    for g in p._action_groups:
        out = [a for a in g._group_actions if "-o" in a.option_strings]
        if outputs is not None and g is not outputs and out:
            g._group_actions.remove(out[0])
            outputs._group_actions.append(out[0])
    for g in p._action_groups:
        g._group_actions.sort(key=lambda a: not a.required)


def build_parser(commands: Iterable[str] | None = None) -> argparse.ArgumentParser:
    """The ``bemap`` parser: every subcommand with the shared option families it names.

    With `commands`, only those are built in full (their modules imported); the others
    are named with their help, for ``bemap --help`` and the choices of a typo's error.
    """
    from bemap._version import __version__

    parser = _Parser(
        prog="bemap", description="Balanced energy minimization disk maps of triangle meshes.")
    parser.add_argument("--version", action="version", version=f"bemap {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND",
                                parser_class=_Parser)
    for name, (_, text) in COMMANDS.items():
        if commands is not None and name not in commands:
            sub.add_parser(name, help=text, description=text)  # named only: never parsed
            continue
        from bemap.cli._common import OPTION_FAMILIES

        module = SUBCOMMANDS[name]
        families = ("common", *module.OPTIONS)
        epilog = f"--plot PNG draws {module.PLOT}." if "plot" in families else None
        p = sub.add_parser(name, help=text, description=text, epilog=epilog,
                           parents=[OPTION_FAMILIES[f] for f in families])  # type: ignore[misc]
        module.add_args(p)
        _order_groups(p)
        p.set_defaults(run=module.run)
    return parser


def _command_in(argv: list[str]) -> str | None:
    """The subcommand `argv` names (its first word that is not an option), if any: the
    only one `main` builds in full (the top-level options take no values)."""
    return next((a for a in argv if not a.startswith("-")), None)


def main(argv: list[str] | None = None) -> int:
    """Run the command line with `argv` (default ``sys.argv[1:]``); return the exit code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(() if (name := _command_in(argv)) is None else (name,))
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: 2 on usage errors, 0 on --help
        return int(exc.code or 0)

    def show(message, category, filename, lineno, file=None, line=None):
        print(f"bemap {args.command}: warning: {message}", file=sys.stderr)

    from bemap.cli._common import UsageError
    from bemap.errors import BemapError

    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = show
        try:
            return int(args.run(args))
        except BemapError as exc:
            if args.debug:
                raise
            print(f"bemap {args.command}: error: {exc}", file=sys.stderr)
            return 1
        except UsageError as exc:
            print(f"bemap {args.command}: usage error: {exc}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            print(f"bemap {args.command}: interrupted", file=sys.stderr)
            return 130
        except Exception as exc:  # the one error boundary: never a traceback without --debug
            if args.debug:
                raise
            print(f"bemap {args.command}: error: {describe_failure(exc)}", file=sys.stderr)
            return 1


def describe_failure(exc: BaseException) -> str:
    """One line naming what failed, for an exception that is not a `BemapError`."""
    if isinstance(exc, OSError):
        what = exc.strerror or str(exc) or type(exc).__name__
        where = f": {exc.filename}" if getattr(exc, "filename", None) else ""
        hints = {errno.ENOSPC: " (the disk is full: free space and run again)",
                 errno.EACCES: " (check the file's permissions)",
                 errno.EISDIR: " (a folder was given where a file is needed)"}
        hint = hints.get(exc.errno or 0, "")
        return f"{what}{where}{hint}"
    if isinstance(exc, RecursionError):
        return "the input is nested too deeply to read (a JSON file with hundreds of levels?)"
    if isinstance(exc, MemoryError):
        return "out of memory: the request is too large for this machine; ask for less"
    text = " ".join(str(exc).split()) or "(no message)"
    return (f"unexpected {type(exc).__name__}: {text[:300]} (this is a bug in bemap: run with "
            "--debug for the traceback and report it)")
