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

from bemap.errors import BemapError, MeshIOError, MethodOptionError
from bemap.io import strict_json
from bemap.jobs import fill_report, prepare_holes
from bemap.jobs.repairs import RepairedInput, Repairs, repair_mesh
from bemap.mesh.core import TriMesh
from bemap.mesh.fill import FilledMesh
from bemap.mesh.repair import UP_AXES
from bemap.parameterization import (
    METHODS,
    DiskMap,
    GEvaluation,
    check_method_options,
    method_options,
)
from bemap.solvers.sparse import BACKENDS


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
    "rings": (1, 100_000),           # --puncture-rings
    "island_margin": (0.0, 0.25),    # param --islands --margin, a fraction of the texture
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
    except MethodOptionError:
        fixed = {"conformal": " (its beta is 0)", "equiareal": " (its beta is 1)"}
        raise UsageError(f"-m {args.method} takes no --beta{fixed.get(args.method, '')}: drop "
                         "--beta, or use -m balanced") from None


def method_call_options(args: argparse.Namespace, log: Progress | None = None
                        ) -> dict[str, Any]:
    """The keyword options for ``METHODS[args.method]`` from the shared method options.

    Every method takes ``backend`` and ``paper``; ``--beta`` goes to a method that
    takes ``beta`` (any other method refuses it: a usage error), and a progress
    callback to a method that takes ``callback``.
    """
    check_beta_option(args)
    takes = method_options(args.method)
    opts: dict[str, Any] = {"backend": args.backend, "paper": getattr(args, "paper", False)}
    if "beta" in takes:
        opts["beta"] = args.beta
    if log is not None and "callback" in takes:
        def progress(ev: GEvaluation) -> None:
            log(f"g(beta = {ev.beta:.4f}) = {ev.energy:.6g} after {ev.iterations} iterations")
        opts["callback"] = progress
    return opts


class RegisteredMethods:
    """The ``-m`` choices: the methods registered when the command line is parsed (a
    method registered after ``import bemap.cli`` is offered too)."""

    def __contains__(self, name: object) -> bool:
        return name in METHODS

    def __iter__(self):
        return iter(sorted(METHODS))


def describe_map(result: DiskMap) -> str:
    """``balanced map, beta = 0.4215, E_beta = 3.21`` (BEM numbers where the method has them)."""
    if result.bem is None:
        return f"{result.method} map"
    return (f"{result.method} map, beta = {result.bem.beta:.4f}, "
            f"E_beta = {result.bem.energy:.6g}")


def _fill_arg(text: str) -> str:
    """argparse type for ``--fill-holes [all]``."""
    if text != "all":
        raise argparse.ArgumentTypeError(f"expected nothing or 'all', got {text!r}")
    return text


def plain_fill(args: argparse.Namespace) -> bool:
    """``--fill-holes`` for a command that keeps the outer loop (``all`` is a usage error)."""
    if args.fill_holes == "all":
        raise UsageError(f"bemap {args.command} keeps the longest loop as the rim: "
                         "'--fill-holes all' is for param and remesh, with --puncture or "
                         "--seam; use --fill-holes")
    return bool(args.fill_holes)


#: the titles of the argument groups of ``--help``: the map, what is done to the input
#: first, and what is written
MAP_GROUP, REPAIRS_GROUP, OUTPUTS_GROUP = "the map", "input repairs", "outputs"


def option_group(parser: argparse.ArgumentParser, title: str) -> Any:
    """The argument group of `parser` titled `title`, made if it has none yet (argparse
    merges a parent's groups by title, so a subcommand adds to its families' groups)."""
    for group in parser._action_groups:
        if group.title == title:
            return group
    return parser.add_argument_group(title)


def _parent(families: dict[str, argparse.ArgumentParser], name: str,
            title: str | None = None) -> Any:
    """A new family `name` in `families`; returns where its options go (its group `title`)."""
    families[name] = p = argparse.ArgumentParser(add_help=False)
    return p if title is None else option_group(p, title)


def _option_families() -> dict[str, argparse.ArgumentParser]:
    """The option families shared by the subcommands, each built once (argparse parents)."""
    out: dict[str, argparse.ArgumentParser] = {}
    p = _parent(out, "common")
    p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                   help="show tracebacks on errors")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    p = _parent(out, "json", OUTPUTS_GROUP)
    p.add_argument("--json", action="store_true",
                   help="print one JSON report on stdout (the same keys every run)")
    p = _parent(out, "solver", MAP_GROUP)
    p.add_argument("--solver", "--backend", dest="backend", default="auto",
                   choices=("auto", *BACKENDS),
                   help="sparse Cholesky backend (default: the fastest installed)")
    p = _parent(out, "method", MAP_GROUP)
    p.add_argument("-m", "--method", default="balanced", choices=RegisteredMethods(),
                   help="the disk map (default: balanced)")
    p.add_argument("--beta", type=beta_arg, default="auto",
                   help="balanced only: the balancing coefficient in [0, 1], or 'auto' "
                        "(beta*, the default)")
    p.add_argument("--paper", action="store_true",
                   help="the published algorithm exactly (no refinement, no fold repair)")
    p = _parent(out, "plot", OUTPUTS_GROUP)
    p.add_argument("--plot", metavar="PNG", help="also draw a picture (what it shows: below)")
    p = _parent(out, "glb", OUTPUTS_GROUP)
    p.add_argument("--glb", metavar="OUT.glb",
                   help="also write the animation as glTF (morph targets, one per frame)")
    p = _parent(out, "ply", OUTPUTS_GROUP)
    p.add_argument("--double", action="store_true",
                   help="PLY outputs in float64 (default float32, what WebGL viewers such as "
                        "three.js take)")
    p = _parent(out, "fill", REPAIRS_GROUP)
    p.add_argument("--fill-holes", nargs="?", const=True, default=False, type=_fill_arg,
                   metavar="all",
                   help="close every boundary loop but the longest with faired patches first; "
                        "'--fill-holes all' closes every loop (then --puncture or --seam "
                        "opens the surface where you choose); outputs keep the input's own "
                        "vertices and faces")
    p = _parent(out, "parts", REPAIRS_GROUP)
    p.add_argument("--weld", nargs="?", type=weld_arg, const=True, default=None, metavar="TOL",
                   help="stitch the surface where it is cut along coincident open edges (the "
                        "UV seams and sharp edges of Blender's PLY and glTF exports): vertices "
                        "within TOL mesh units (default 1e-6 of the size) are merged")
    p.add_argument("--split-nonmanifold", action="store_true",
                   help="cut the surface into manifold sheets where an edge has more than two "
                        "faces or two parts touch at a vertex (after --weld)")
    p.add_argument("--keep-largest", action="store_true",
                   help="keep only the connected part with the most faces")
    p.add_argument("--component", type=int, metavar="K",
                   help="keep only connected part K (numbered by first face, as errors list "
                        "them)")
    p = _parent(out, "repair", REPAIRS_GROUP)
    p.add_argument("--outer-vertex", type=int, metavar="V",
                   help="with --fill-holes: keep the loop through vertex V (default: longest)")
    p.add_argument("--keep-filled", action="store_true",
                   help="with --fill-holes: write the patches too")
    p.add_argument("--remove-unreferenced", action="store_true",
                   help="drop vertices that belong to no face (else they are an error)")
    p.add_argument("--remove-ears", action="store_true",
                   help="drop leaf faces whose tip vertex has no interior neighbour")
    p.add_argument("--puncture", nargs="?", type=int, const=-1, default=None, metavar="V",
                   help="open a closed genus-0 surface into a disk first: cut out vertex V "
                        "(default: the lowest along --up) and its faces; outputs have the other "
                        "vertices, in order")
    p.add_argument("--up", choices=UP_AXES, default="y",
                   help="with --puncture and no V: cut out the lowest vertex along this axis "
                        "(default y, as glTF and scanners; z for Blender's own and most STL "
                        "files; auto: the tip of the surface's longest axis; a downward axis "
                        "is written --up=-y)")
    p.add_argument("--puncture-rings", type=int_arg("rings"), default=1, metavar="K",
                   help="with --puncture: remove K rings of faces around the vertex (default 1)")
    p.add_argument("--seam", metavar="FILE",
                   help="open a closed genus-0 surface into a disk by cutting it along a path "
                        "of its edges: a file of the path's vertex indices in order (whitespace- "
                        "or comma-separated, or a JSON list); outputs have the input's "
                        "vertices, then a copy of each inner seam vertex")
    return out


def read_vertex_list(path: str, mesh: TriMesh, *, name: str, what: str) -> np.ndarray:
    """Vertex indices from a file: a JSON list (or a landmark file's ``FILE.json#key``,
    keyed by `name`), or integers separated by whitespace or commas.

    Raises
    ------
    MeshIOError
        An unreadable file, something other than integers, or indices outside `mesh`.
    """
    from bemap.applications.landmarks import read_landmark_list

    if path.lower().split("#")[0].endswith(".json"):
        return read_landmark_list(path, mesh, name=name)
    try:
        text = Path(path).read_text(encoding="utf-8")
        idx = np.array(text.replace(",", " ").split()).astype(np.int64)
    except (OSError, UnicodeDecodeError) as exc:
        raise MeshIOError(f"cannot read the {what} file {path}: {exc}") from None
    except (ValueError, OverflowError):
        raise MeshIOError(f"the {what} file {path} holds something other than integers; give "
                          "vertex indices separated by whitespace, or a JSON list") from None
    if idx.size and (idx.min() < 0 or idx.max() >= mesh.n_vertices):
        raise MeshIOError(f"the {what} file {path} names vertices outside 0..{mesh.n_vertices - 1}"
                          f" (found {idx.min()}..{idx.max()}); indices are zero-based")
    return idx


def weld_arg(text: str) -> float:
    """argparse type for ``--weld TOL``: a finite distance >= 0 in mesh units."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a distance in mesh units, got {text!r}"
                                         ) from None
    if not (np.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"expected a finite distance >= 0, got {text!r}")
    return value


def repairs_from_args(args: argparse.Namespace, mesh: TriMesh) -> Repairs:
    """The `bemap.jobs.Repairs` that a command's options ask for (a usage error on a wrong
    combination)."""
    seam = None
    if getattr(args, "seam", None) is not None:
        seam = read_vertex_list(args.seam, mesh, name="seam", what="seam")
    punct = getattr(args, "puncture", None)
    try:
        weld = getattr(args, "weld", None)
        return Repairs(weld=False if weld is None else weld,
                       split_nonmanifold=getattr(args, "split_nonmanifold", False),
                       keep_largest=getattr(args, "keep_largest", False),
                       component=getattr(args, "component", None),
                       remove_unreferenced=getattr(args, "remove_unreferenced", False),
                       remove_ears=getattr(args, "remove_ears", False),
                       puncture=None if punct is None else (True if punct == -1 else punct),
                       puncture_rings=getattr(args, "puncture_rings", 1),
                       up=getattr(args, "up", "y"), seam=seam,
                       fill_all=getattr(args, "fill_holes", False) == "all")
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def apply_repairs(mesh: TriMesh, args: argparse.Namespace, log: Progress, *, fill: bool = True
                  ) -> tuple[TriMesh, dict[str, Any], FilledMesh | None, RepairedInput]:
    """Run the repairs the user asked for; return the mesh, a report, the hole filling and
    the repairs' record (`bemap.jobs.RepairedInput`: what is the input's own).

    With ``fill=False`` the holes are left to the caller's job (`bemap.jobs.param_job`
    fills them itself); the option checks are the same. ``--fill-holes all`` is a repair
    of its own (every loop closed before the puncture or seam): ``args.fill_holes`` is
    then False for the caller.
    """
    if not args.fill_holes and (getattr(args, "outer_vertex", None) is not None
                                or getattr(args, "keep_filled", False)):
        raise UsageError("--outer-vertex and --keep-filled need --fill-holes")
    if args.fill_holes == "all" and (getattr(args, "outer_vertex", None) is not None
                                     or getattr(args, "keep_filled", False)):
        raise UsageError("--outer-vertex and --keep-filled keep the outer loop: not with "
                         "--fill-holes all")
    repairs = repairs_from_args(args, mesh)
    if args.fill_holes == "all":
        args.fill_holes = False
    try:
        done = repair_mesh(mesh, repairs, log=log)
    except ValueError as exc:
        if isinstance(exc, BemapError):
            raise
        raise UsageError(str(exc)) from None
    mesh, info = done.mesh, dict(done.report)
    filled = None
    if fill:
        mesh, filled = prepare_holes(mesh, fill=args.fill_holes,
                                     outer_vertex=getattr(args, "outer_vertex", None), log=log)
        info.update(fill_report(filled))
    return mesh, info, filled, done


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
        hint = ""
        if low.endswith((".npy", ".csv")) and ".obj" in allowed and ".npy" not in allowed:
            hint = ("; .npy and .csv hold a map alone, which is what `bemap param` writes: this "
                    "command writes a mesh")
        raise MeshIOError(f"cannot write {path}: the suffix picks the format, use one of "
                          f"{', '.join(allowed)}{hint}")
    target = Path(path)
    folder = target.parent
    if not folder.is_dir():
        raise MeshIOError(f"cannot write {path}: folder {folder} does not exist; create it first")
    if target.is_dir():
        raise MeshIOError(f"cannot write {path}: it is an existing folder; name a file")
    for src in inputs:
        if src and same_file(target, Path(src)):
            raise MeshIOError(f"cannot write {path}: it is the input {src}; writing there "
                              "would overwrite your data, name another file")


def check_distinct_outputs(outputs: dict[str, str | None]) -> None:
    """Fail before any work when two outputs of one command name the same file.

    `outputs` maps a description (``"--plot"``) to a path (None: not written).
    """
    seen: dict[Path, str] = {}
    for what, path in outputs.items():
        if not path:
            continue
        key = Path(path).resolve()
        if key in seen:
            raise UsageError(f"{what} and {seen[key]} both write {path}; the second would "
                             "overwrite the first: name two files")
        seen[key] = what


def same_file(a: Path, b: Path) -> bool:
    """Whether `a` and `b` name one file (both existing), or one path (else)."""
    try:
        return a.exists() and b.exists() and a.samefile(b)
    except OSError:
        return a.resolve() == b.resolve()


#: the shared option families; a subcommand lists the ones it takes in its ``OPTIONS``
OPTION_FAMILIES = _option_families()
