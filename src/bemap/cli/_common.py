"""Helpers shared by the subcommands."""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from bemap.errors import MeshIOError, MethodOptionError
from bemap.io import strict_json
from bemap.mesh.core import TriMesh
from bemap.mesh.fill import FilledMesh, fill_holes
from bemap.mesh.repair import remove_ears, remove_unreferenced
from bemap.parameterization import check_method_options


def beta_arg(text: str) -> float | str:
    """argparse type for ``--beta``: "auto" or a number in [0, 1]."""
    if text == "auto":
        return "auto"
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected 'auto' or a number in [0, 1], got {text!r}"
                                         ) from None
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"beta must lie in [0, 1], got {value}")
    return value


#: the documented limits on every size a user controls (README, "Limits"); each is checked
#: when the command line is parsed, before any work or allocation
LIMITS: dict[str, tuple[float, float]] = {
    "size": (16, 4096),              # video frame width and height, pixels
    "frames": (2, 5000),             # morph frames
    "vertices": (10, 2_000_000),     # remesh / morph / broadcast lattice vertices
    "fps": (1, 120),
    "syllable_seconds": (0.05, 10.0),
    "iterations": (1, 1000),
    "workers": (1, 64),
    "retries": (0, 10),
    "max_faces": (1, 100_000_000),
    "max_mb": (0.001, 1_000_000.0),
    "margin": (0.0, 1e9),
    "lambda2": (1e-12, 1e12),
}
#: frames in one glTF file: its morph targets, and their weights track, grow with the square
GLB_MAX_FRAMES = 1000
#: characters of text in one broadcast
TEXT_MAX_CHARACTERS = 1000


def _bounded(name: str, kind: type, noun: str) -> Callable[[str], Any]:
    lo, hi = (kind(x) for x in LIMITS[name])
    span = f"[{lo:,}, {hi:,}]" if kind is int else f"[{lo:g}, {hi:g}]"

    def parse(text: str) -> Any:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {noun} in {span}, got {text!r}"
                                             ) from None
        if not (np.isfinite(value) and lo <= value <= hi):
            raise argparse.ArgumentTypeError(f"expected {noun} in {span} (the documented "
                                             f"limit), got {text!r}")
        return value
    return parse


def int_arg(name: str) -> Callable[[str], int]:
    """argparse type: an integer within ``LIMITS[name]`` (inclusive)."""
    return _bounded(name, int, "an integer")


def float_arg(name: str) -> Callable[[str], float]:
    """argparse type: a finite number within ``LIMITS[name]`` (inclusive)."""
    return _bounded(name, float, "a finite number")


def size_arg(text: str) -> tuple[int, int]:
    """argparse type for ``--size WxH`` (video frames), each side within ``LIMITS["size"]``."""
    lo, hi = (int(x) for x in LIMITS["size"])
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WxH such as 640x480, got {text!r}") from None
    if not (lo <= w <= hi and lo <= h <= hi):
        raise argparse.ArgumentTypeError(f"expected each side of the frame in [{lo}, {hi}] "
                                         f"pixels (the documented limit), got {text!r}")
    return w, h


def check_beta_option(args: argparse.Namespace) -> None:
    """``--beta VALUE`` only for the methods that take beta (a usage error otherwise)."""
    if args.beta == "auto":
        return
    try:
        check_method_options(args.method, {"beta": args.beta})
    except MethodOptionError as exc:
        raise UsageError(f"{exc} (drop --beta, or use -m balanced)") from None


def add_repair_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--fill-holes", action="store_true",
                   help="close every boundary loop but the outer one with faired patches")
    p.add_argument("--outer-vertex", type=int, metavar="V",
                   help="with --fill-holes: keep the loop through vertex V (default: longest)")
    p.add_argument("--keep-filled", action="store_true",
                   help="with --fill-holes: write the patches too (default: the input's "
                        "vertices and faces only)")
    p.add_argument("--remove-unreferenced", action="store_true",
                   help="drop vertices that belong to no face (else they are an error)")
    p.add_argument("--remove-ears", action="store_true",
                   help="drop leaf faces whose tip vertex has no interior neighbour")


def apply_repairs(mesh: TriMesh, args: argparse.Namespace, log: Progress
                  ) -> tuple[TriMesh, dict[str, Any], FilledMesh | None]:
    """Run the repairs the user asked for; return the mesh, a report and the hole filling."""
    info: dict[str, Any] = {}
    filled = None
    if args.remove_unreferenced:
        r = remove_unreferenced(mesh)
        info["removed_unreferenced"] = mesh.n_vertices - r.mesh.n_vertices
        log(f"removed {info['removed_unreferenced']} unreferenced vertices")
        mesh = r.mesh
    if args.remove_ears:
        r = remove_ears(mesh)
        info["removed_ear_faces"] = mesh.n_faces - r.mesh.n_faces
        log(f"removed {info['removed_ear_faces']} ear faces")
        mesh = r.mesh
    if args.fill_holes:
        filled = fill_holes(mesh, outer_vertex=args.outer_vertex)
        info["filled_loops"] = [len(lp) for lp in filled.filled_loops]
        info["added_vertices"] = int(filled.added_vertices.size)
        info["added_faces"] = int(filled.added_faces.size)
        log(f"filled {plural(len(filled.filled_loops), 'hole')} with "
            f"{plural(info['added_vertices'], 'vertex', 'vertices')}")
        mesh = filled.mesh
    elif args.outer_vertex is not None or args.keep_filled:
        raise UsageError("--outer-vertex and --keep-filled need --fill-holes")
    return mesh, info, filled


class UsageError(Exception):
    """A wrong combination of command-line options (exit code 2)."""


class Progress:
    """Progress lines on stderr, only when stderr is a terminal and not ``--quiet``."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.on = (not getattr(args, "quiet", False)) and sys.stderr.isatty()
        self.command = args.command
        self.t0 = time.perf_counter()

    def __call__(self, message: str) -> None:
        if self.on:
            print(f"[{time.perf_counter() - self.t0:7.2f}s] {message}", file=sys.stderr,
                  flush=True)


def plural(n: int, word: str, many: str | None = None) -> str:
    """``"1 syllable"``, ``"3 syllables"``.

    Examples
    --------
    >>> plural(1, "syllable"), plural(2, "fold"), plural(0, "vertex", "vertices")
    ('1 syllable', '2 folds', '0 vertices')
    """
    return f"{n} {word if n == 1 else (many or word + 's')}"


def emit_json(obj: dict[str, Any]) -> None:
    """Print `obj` as one line of strict JSON (undefined numbers as null)."""
    print(json.dumps(strict_json(obj), indent=None, allow_nan=False))


def check_output_suffix(path: str, allowed: tuple[str, ...], *, inputs: tuple[str, ...] = ()
                        ) -> None:
    """Fail before any work when an output cannot be written.

    Refused: a suffix (any case) that picks no format, a folder that does not exist,
    a path that is an existing folder, and a path that is one of the `inputs` (the
    output would overwrite the data it is made from).
    """
    low = path.lower()
    if not low.endswith(allowed):
        raise MeshIOError(f"cannot write {path}: the suffix picks the format, use one of "
                          f"{', '.join(allowed)}")
    target = Path(path)
    folder = target.parent
    if not folder.is_dir():
        raise MeshIOError(f"cannot write {path}: folder {folder} does not exist; create it first")
    if target.is_dir():
        raise MeshIOError(f"cannot write {path}: it is an existing folder; name a file")
    for src in inputs:
        if src and _same_file(target, Path(src)):
            raise MeshIOError(f"cannot write {path}: it is the input {src}; writing there "
                              "would overwrite your data, name another file")


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and a.samefile(b)
    except OSError:
        return a.resolve() == b.resolve()
