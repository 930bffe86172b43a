"""The repairs a user asks for, in one order for the CLI, the batch and Python.

weld -> split non-manifold places -> keep a part -> drop unreferenced vertices -> drop
ears -> close every hole -> puncture or seam. Vertex indices a user gives (``puncture``,
``seam``) name the input file's vertices, whatever the repairs before them renumbered.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.errors import BemapError
from bemap.mesh.core import TriMesh
from bemap.mesh.fill import fill_holes
from bemap.mesh.repair import (
    cut_seam,
    default_puncture_vertex,
    keep_faces,
    puncture,
    remove_ears,
    remove_unreferenced,
)
from bemap.mesh.weld import keep_component, keep_largest, split_nonmanifold, weld

__all__ = ["RepairedInput", "Repairs", "repair_mesh"]


@dataclass(frozen=True)
class Repairs:
    """What to repair, as the command line's options say it.

    Attributes
    ----------
    weld : bool or float
        Stitch coincident open edges (`bemap.weld`): True for the default tolerance,
        a number for a tolerance in mesh units, False (default) for none.
    split_nonmanifold : bool
        Cut the surface at its non-manifold edges and vertices (`bemap.split_nonmanifold`).
    keep_largest : bool
        Keep the part with the most faces (`bemap.keep_largest`).
    component : int, optional
        Keep this part (`bemap.keep_component`).
    remove_unreferenced, remove_ears : bool
        `bemap.remove_unreferenced`, `bemap.remove_ears`.
    puncture : int or bool, optional
        Open a closed surface at this input vertex (True: `default_puncture_vertex`).
    puncture_rings : int
        Rings of faces the puncture removes.
    up : str
        Where a puncture without a vertex cuts: the lowest vertex along this axis
        (`bemap.mesh.repair.UP_AXES`; ``auto``: the tip of the longest axis).
    seam : (k,) int array, optional
        Open a closed surface along this path of input vertices (`bemap.cut_seam`).
    fill_all : bool
        Close every boundary loop first (`bemap.fill_holes` with ``keep_outer=False``),
        before the puncture or the seam opens the surface where the user chose.
    """

    weld: bool | float = False
    split_nonmanifold: bool = False
    keep_largest: bool = False
    component: int | None = None
    remove_unreferenced: bool = False
    remove_ears: bool = False
    puncture: int | bool | None = None
    puncture_rings: int = 1
    up: str = "y"
    seam: IndexArray | None = field(default=None)
    fill_all: bool = False

    def __post_init__(self) -> None:
        if self.fill_all and not (self.punctures or self.seam is not None):
            raise ValueError("--fill-holes all closes every hole, the rim too: open the "
                             "closed surface where you want its rim with --puncture [V] or "
                             "--seam FILE (or use --fill-holes, which keeps the longest loop)")
        if self.keep_largest and self.component is not None:
            raise ValueError("--keep-largest and --component both choose the part to keep: "
                             "give one")
        if self.punctures and self.seam is not None:
            raise ValueError("--puncture and --seam both open a closed surface: give one")
        if self.puncture_rings != 1 and not self.punctures:
            raise ValueError("--puncture-rings needs --puncture")

    @property
    def punctures(self) -> bool:
        """Whether a puncture is asked for (vertex 0 is one)."""
        return self.puncture is not None and self.puncture is not False


@dataclass(frozen=True)
class RepairedInput:
    """The surface to compute on and how it came from the input.

    Attributes
    ----------
    mesh : TriMesh
    report : dict
        What each repair did (the keys of ``bemap param --json``).
    input_vertex : (n',) int array
        Input index of every vertex of `mesh` (-1: a vertex a seam or a patch added).
    input_face : (m',) int array
        Input index of every face of `mesh` (-1: a patch face of ``fill_all``).
    """

    mesh: TriMesh
    report: dict[str, Any]
    input_vertex: IndexArray
    input_face: IndexArray

    def on_input(self, uv: FloatArray) -> tuple[TriMesh, FloatArray]:
        """The input's own faces that are left, with their vertices (patches dropped), and
        the rows of `uv` (one per vertex of `mesh`) on them."""
        keep = self.input_face >= 0
        if keep.all():
            return self.mesh, np.asarray(uv)
        r = keep_faces(self.mesh, keep)
        return r.mesh, np.asarray(uv)[r.kept_vertices]


@contextlib.contextmanager
def _named(option: str) -> Iterator[None]:
    """Prefix a repair's own argument errors with the option that passed the argument
    (a mesh error, also a ValueError, goes through as it is)."""
    try:
        yield
    except ValueError as exc:
        if isinstance(exc, BemapError):
            raise
        raise ValueError(f"{option}: {exc}") from None


def _current(index: int, where: IndexArray, what: str) -> int:
    """The current index of input vertex `index` (where[index]), or a ValueError."""
    if isinstance(index, bool) or not 0 <= index < len(where):
        raise ValueError(f"{what}: vertex {index} is not in the input (its vertices are "
                         f"0..{len(where) - 1})")
    now = int(where[index])
    if now < 0:
        raise ValueError(f"{what}: vertex {index} of the input was removed by the repairs "
                         "before it (--keep-largest, --component, --remove-unreferenced, "
                         "--remove-ears): name a vertex that is kept")
    return now


def repair_mesh(mesh: TriMesh, repairs: Repairs, *,
                log: Callable[[str], None] | None = None) -> RepairedInput:
    """Apply `repairs` to `mesh` in the documented order.

    Parameters
    ----------
    mesh : TriMesh
        As read.
    repairs : Repairs
    log : callable, optional
        Told what each repair did.

    Returns
    -------
    RepairedInput

    Raises
    ------
    ValueError
        A vertex index out of range or removed by an earlier repair, or a repair's own
        argument error (`bemap.weld`, `bemap.puncture`, `bemap.cut_seam`); the message
        names the option.
    NotADiskError
        From `bemap.puncture` / `bemap.cut_seam` when the surface is not a sphere.

    Examples
    --------
    >>> V = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 0, 0], [1, 1, 0], [0, 1, 0]]
    >>> r = repair_mesh(TriMesh(V, [[0, 1, 2], [3, 4, 5]]), Repairs(weld=True))
    >>> r.mesh.n_vertices, r.report["welded"]["merged_vertices"]
    (4, 2)
    """
    say = log or (lambda message: None)
    track = _Origins(mesh.n_vertices, mesh.n_faces)
    info: dict[str, Any] = {}
    for step in _STEPS:
        mesh = step(mesh, repairs, track, info, say)
    return RepairedInput(mesh, info, track.origin, track.face_origin)


class _Origins:
    """Where each input vertex is now, and where each current vertex and face came from,
    kept through the repairs (-1: removed, or added by a repair)."""

    def __init__(self, n_vertices: int, n_faces: int) -> None:
        self.n_input = n_vertices
        self.where = np.arange(n_vertices, dtype=np.int64)    # current index of input vertex
        self.origin = np.arange(n_vertices, dtype=np.int64)   # input index of current vertex
        self.face_origin = np.arange(n_faces, dtype=np.int64)

    def subset(self, kept: IndexArray, kept_faces: IndexArray) -> None:
        """The current mesh kept `kept` vertices and `kept_faces` faces, in order."""
        self.face_origin = self.face_origin[kept_faces]
        now = np.full(len(self.origin), -1, dtype=np.int64)
        now[kept] = np.arange(kept.size)
        self.where = self._moved(now)
        self.origin = self.origin[kept]

    def moved(self, now: IndexArray, kept: IndexArray) -> None:
        """Current vertex i is now vertex now[i]; the new vertices came from `kept`."""
        self.where = self._moved(now)
        self.origin = self.origin[kept]

    def added(self, vertices: int, faces: int = 0) -> None:
        """A repair appended new vertices and faces, not the input's."""
        self.origin = np.concatenate([self.origin, np.full(vertices, -1)])
        self.face_origin = np.concatenate([self.face_origin, np.full(faces, -1)])

    def current(self, index: int, what: str) -> int:
        """The current index of input vertex `index`, or a ValueError naming `what`."""
        return _current(index, self.where, what)

    def _moved(self, now: IndexArray) -> IndexArray:
        return np.where(self.where >= 0, now[np.maximum(self.where, 0)], -1)


_Say = Callable[[str], None]


def _weld_step(mesh: TriMesh, repairs: Repairs, track: _Origins, info: dict[str, Any],
               say: _Say) -> TriMesh:
    if repairs.weld is False:
        return mesh
    tol = None if repairs.weld is True else float(repairs.weld)
    with _named("--weld"):
        w = weld(mesh, tolerance=tol)
    info["welded"] = {"merged_vertices": w.merged, "tolerance": w.tolerance,
                      "point_contacts": w.point_contacts}
    say(f"welded {w.merged} vertices (within {w.tolerance:.3g}); {w.mesh.n_vertices} left")
    track.moved(w.vertex_map, w.kept_vertices)
    return w.mesh


def _split_step(mesh: TriMesh, repairs: Repairs, track: _Origins, info: dict[str, Any],
                say: _Say) -> TriMesh:
    if not repairs.split_nonmanifold:
        return mesh
    r = split_nonmanifold(mesh)
    info["split_nonmanifold"] = {"added_vertices": r.mesh.n_vertices - mesh.n_vertices}
    say(f"split the non-manifold places: {r.mesh.n_vertices - mesh.n_vertices} vertices added")
    first_copy = np.full(mesh.n_vertices, -1, dtype=np.int64)
    first_copy[r.kept_vertices[::-1]] = np.arange(r.kept_vertices.size)[::-1]
    track.moved(first_copy, r.kept_vertices)
    return r.mesh


def _part_step(mesh: TriMesh, repairs: Repairs, track: _Origins, info: dict[str, Any],
               say: _Say) -> TriMesh:
    if not (repairs.keep_largest or repairs.component is not None):
        return mesh
    with _named("--component"):
        r = keep_largest(mesh) if repairs.keep_largest else \
            keep_component(mesh, repairs.component)  # type: ignore[arg-type]
    info["kept_part"] = {"faces": int(r.kept_faces.size),
                         "removed_faces": mesh.n_faces - int(r.kept_faces.size)}
    say(f"kept a part of {r.kept_faces.size} faces, removed "
        f"{info['kept_part']['removed_faces']}")
    track.subset(r.kept_vertices, r.kept_faces)
    return r.mesh


def _removals_step(mesh: TriMesh, repairs: Repairs, track: _Origins, info: dict[str, Any],
                   say: _Say) -> TriMesh:
    """``--remove-unreferenced``, then ``--remove-ears``: each keeps a subset, in order."""
    for on, remove, key, count, what in (
            (repairs.remove_unreferenced, remove_unreferenced, "removed_unreferenced",
             "n_vertices", "unreferenced vertices"),
            (repairs.remove_ears, remove_ears, "removed_ear_faces", "n_faces", "ear faces")):
        if on:
            r = remove(mesh)
            info[key] = getattr(mesh, count) - getattr(r.mesh, count)
            say(f"removed {info[key]} {what}")
            track.subset(r.kept_vertices, r.kept_faces)
            mesh = r.mesh
    return mesh


def _fill_all_step(mesh: TriMesh, repairs: Repairs, track: _Origins, info: dict[str, Any],
                   say: _Say) -> TriMesh:
    if not repairs.fill_all:
        return mesh
    filled = fill_holes(mesh, keep_outer=False)
    info["filled_all"] = {"loops": [len(lp) for lp in filled.filled_loops],
                          "added_vertices": int(filled.added_vertices.size),
                          "added_faces": int(filled.added_faces.size)}
    say(f"closed all {len(filled.filled_loops)} boundary loops")
    track.added(filled.added_vertices.size, filled.added_faces.size)
    return filled.mesh


def _puncture_step(mesh: TriMesh, repairs: Repairs, track: _Origins, info: dict[str, Any],
                   say: _Say) -> TriMesh:
    if not repairs.punctures:
        return mesh
    asked = None if repairs.puncture is True else int(repairs.puncture or 0)
    with _named("--up"):
        pole = default_puncture_vertex(mesh, up=repairs.up)
    v = pole if asked is None else track.current(asked, "--puncture")
    with _named("--puncture"):
        r = puncture(mesh, vertex=v, rings=repairs.puncture_rings)
    info["punctured"] = {"vertex": int(track.origin[v]), "rings": repairs.puncture_rings,
                         "removed_vertices": mesh.n_vertices - r.mesh.n_vertices,
                         "removed_faces": mesh.n_faces - r.mesh.n_faces,
                         "kept_vertices": track.origin[r.kept_vertices].tolist()
                         if r.kept_vertices.size <= 64 else None}
    say(f"punctured at vertex {info['punctured']['vertex']}: removed "
        f"{info['punctured']['removed_faces']} faces")
    track.subset(r.kept_vertices, r.kept_faces)
    return r.mesh


def _seam_step(mesh: TriMesh, repairs: Repairs, track: _Origins, info: dict[str, Any],
               say: _Say) -> TriMesh:
    if repairs.seam is None:
        return mesh
    path = np.asarray(repairs.seam, dtype=np.int64)
    outside = path[(path < 0) | (path >= track.n_input)]
    if outside.size:
        track.current(int(outside[0]), "--seam")
    now = track.where[path]
    if (now < 0).any():
        track.current(int(path[now < 0][0]), "--seam")
    with _named("--seam"):
        r = cut_seam(mesh, now)
    info["seam"] = {"vertices": int(path.size),
                    "added_vertices": r.mesh.n_vertices - mesh.n_vertices,
                    "boundary_vertices": int(2 * (path.size - 1))}
    say(f"cut along a seam of {path.size - 1} edges")
    track.added(r.mesh.n_vertices - mesh.n_vertices)
    return r.mesh


#: the repairs in their documented order (`Repairs`)
_STEPS = (_weld_step, _split_step, _part_step, _removals_step, _fill_all_step, _puncture_step,
          _seam_step)
