"""The ``bemap`` command line: param, metrics, remesh, register, morph, broadcast, fuse,
batch, demo.

Exit codes: 0 success, 1 a mesh, solver or file error (one line, no traceback
unless ``--debug``), 2 a usage error.
"""

from __future__ import annotations

import argparse
import sys
import warnings

from bemap.cli import _batch, _broadcast, _demo, _fuse, _metrics, _morph, _param, _register, _remesh
from bemap.cli._common import UsageError
from bemap.errors import BemapError

__all__ = ["main"]

SUBCOMMANDS = {"param": _param, "metrics": _metrics, "remesh": _remesh,
               "register": _register, "morph": _morph, "broadcast": _broadcast, "fuse": _fuse,
               "batch": _batch, "demo": _demo}


def main(argv: list[str] | None = None) -> int:
    """Run the command line with `argv` (default ``sys.argv[1:]``); return the exit code."""
    from bemap import __version__

    parser = argparse.ArgumentParser(
        prog="bemap", description="Balanced energy minimization disk maps of triangle meshes.")
    parser.add_argument("--version", action="version", version=f"bemap {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, module in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                       help="show tracebacks on errors")
        p.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
        module.add_args(p)
        p.set_defaults(run=module.run)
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
