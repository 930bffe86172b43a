"""The ``bemap`` command line: param, metrics, remesh, register, morph, broadcast, fuse,
batch, demo, example.

Exit codes: 0 success, 1 a mesh, solver or file error (one line, no traceback
unless ``--debug``), 2 a usage error.
"""

from __future__ import annotations

import argparse
import errno
import sys
import warnings
from typing import NoReturn

from bemap.cli import (
    _batch,
    _blender,
    _broadcast,
    _demo,
    _example,
    _fuse,
    _metrics,
    _morph,
    _param,
    _register,
    _remesh,
)
from bemap.cli._common import (
    MAP_GROUP,
    OPTION_FAMILIES,
    OUTPUTS_GROUP,
    REPAIRS_GROUP,
    UsageError,
)
from bemap.errors import BemapError

__all__ = ["build_parser", "describe_failure", "main"]

SUBCOMMANDS = {"param": _param, "metrics": _metrics, "remesh": _remesh,
               "register": _register, "morph": _morph, "broadcast": _broadcast, "fuse": _fuse,
               "batch": _batch, "demo": _demo, "example": _example, "blender-addon": _blender}


class _Parser(argparse.ArgumentParser):
    """argparse with one-line usage errors: ``PROG: usage error: MESSAGE (see PROG --help)``."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: usage error: {message} (see {self.prog} --help)\n")


def _order_groups(p: argparse.ArgumentParser) -> None:
    """``--help`` in the order a run goes: the input and its repairs, the map, the outputs
    (``-o`` with the outputs where the command has that group, required options first)."""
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


def build_parser() -> argparse.ArgumentParser:
    """The ``bemap`` parser: every subcommand with the shared option families it names."""
    from bemap._version import __version__

    parser = _Parser(
        prog="bemap", description="Balanced energy minimization disk maps of triangle meshes.")
    parser.add_argument("--version", action="version", version=f"bemap {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND",
                                parser_class=_Parser)
    for name, module in SUBCOMMANDS.items():
        families = ("common", *module.OPTIONS)
        epilog = f"--plot PNG draws {module.PLOT}." if "plot" in families else None
        p = sub.add_parser(name, help=module.HELP, description=module.HELP, epilog=epilog,
                           parents=[OPTION_FAMILIES[f] for f in families])  # type: ignore[misc]
        module.add_args(p)
        _order_groups(p)
        p.set_defaults(run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line with `argv` (default ``sys.argv[1:]``); return the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: 2 on usage errors, 0 on --help
        return int(exc.code or 0)

    def show(message, category, filename, lineno, file=None, line=None):
        print(f"bemap {args.command}: warning: {message}", file=sys.stderr)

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
