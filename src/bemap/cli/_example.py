"""``bemap example``: write one of bemap's example data sets (the Lion, a face set)."""

from __future__ import annotations

import argparse
from pathlib import Path

from bemap.cli._common import UsageError, check_output_suffix, emit_json
from bemap.examples import EXAMPLES, write_example
from bemap.io import MESH_SUFFIXES

OPTIONS = ("json",)


def add_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("name", choices=sorted(EXAMPLES),
                   help="; ".join(f"{k}: {v}" for k, v in EXAMPLES.items()))
    p.add_argument("-o", "--output", required=True,
                   help="a mesh file for lion (.ply, .obj, .off, .stl), a folder for faces")


def run(args: argparse.Namespace) -> int:
    out = Path(args.output)
    if args.name == "lion":
        check_output_suffix(args.output, MESH_SUFFIXES)
    elif out.exists() and not out.is_dir():
        raise UsageError(f"-o {out} is an existing file; the face set is a folder: name a "
                         "folder (it is created if missing)")
    written = write_example(args.name, out)
    if args.json:
        emit_json({"example": args.name, "output": str(out),
                   "written": [str(p) for p in written]})
    elif not args.quiet:
        where = out if args.name == "lion" else f"{out}/ ({len(written)} files)"
        print(f"example {args.name} -> {where}")
    return 0
