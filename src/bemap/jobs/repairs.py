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
    n_input = mesh.n_vertices
    where = np.arange(n_input, dtype=np.int64)    # current index of each input vertex
    origin = np.arange(n_input, dtype=np.int64)   # input index of each current vertex
    face_origin = np.arange(mesh.n_faces, dtype=np.int64)
    info: dict[str, Any] = {}

    def subset(kept: IndexArray, kept_faces: IndexArray) -> None:
        nonlocal where, origin, face_origin
        face_origin = face_origin[kept_faces]
        now = np.full(len(origin), -1, dtype=np.int64)
        now[kept] = np.arange(kept.size)
        where = np.where(where >= 0, now[np.maximum(where, 0)], -1)
        origin = origin[kept]

    if repairs.weld is not False:
        tol = None if repairs.weld is True else float(repairs.weld)
        with _named("--weld"):
            w = weld(mesh, tolerance=tol)
        info["welded"] = {"merged_vertices": w.merged, "tolerance": w.tolerance,
                          "point_contacts": w.point_contacts}
        say(f"welded {w.merged} vertices (within {w.tolerance:.3g}); "
            f"{w.mesh.n_vertices} left")
        where = w.vertex_map[where]
        origin = origin[w.kept_vertices]
        mesh = w.mesh
    if repairs.split_nonmanifold:
        r = split_nonmanifold(mesh)
        info["split_nonmanifold"] = {"added_vertices": r.mesh.n_vertices - mesh.n_vertices}
        say(f"split the non-manifold places: {r.mesh.n_vertices - mesh.n_vertices} vertices "
            "added")
        first_copy = np.full(mesh.n_vertices, -1, dtype=np.int64)
        first_copy[r.kept_vertices[::-1]] = np.arange(r.kept_vertices.size)[::-1]
        where = np.where(where >= 0, first_copy[np.maximum(where, 0)], -1)
        origin = origin[r.kept_vertices]
        mesh = r.mesh
    if repairs.keep_largest or repairs.component is not None:
        with _named("--component"):
            r = keep_largest(mesh) if repairs.keep_largest else \
                keep_component(mesh, repairs.component)  # type: ignore[arg-type]
        info["kept_part"] = {"faces": int(r.kept_faces.size),
                             "removed_faces": mesh.n_faces - int(r.kept_faces.size)}
        say(f"kept a part of {r.kept_faces.size} faces, removed "
            f"{info['kept_part']['removed_faces']}")
        subset(r.kept_vertices, r.kept_faces)
        mesh = r.mesh
    if repairs.remove_unreferenced:
        r = remove_unreferenced(mesh)
        info["removed_unreferenced"] = mesh.n_vertices - r.mesh.n_vertices
        say(f"removed {info['removed_unreferenced']} unreferenced vertices")
        subset(r.kept_vertices, r.kept_faces)
        mesh = r.mesh
    if repairs.remove_ears:
        r = remove_ears(mesh)
        info["removed_ear_faces"] = mesh.n_faces - r.mesh.n_faces
        say(f"removed {info['removed_ear_faces']} ear faces")
        subset(r.kept_vertices, r.kept_faces)
        mesh = r.mesh
    if repairs.fill_all:
        filled = fill_holes(mesh, keep_outer=False)
        info["filled_all"] = {"loops": [len(lp) for lp in filled.filled_loops],
                              "added_vertices": int(filled.added_vertices.size),
                              "added_faces": int(filled.added_faces.size)}
        say(f"closed all {len(filled.filled_loops)} boundary loops")
        origin = np.concatenate([origin, np.full(filled.added_vertices.size, -1)])
        face_origin = np.concatenate([face_origin, np.full(filled.added_faces.size, -1)])
        mesh = filled.mesh
    if repairs.punctures:
        asked = None if repairs.puncture is True else int(repairs.puncture or 0)
        with _named("--up"):
            pole = default_puncture_vertex(mesh, up=repairs.up)
        v = pole if asked is None else \
            _current(asked, where, "--puncture")
        with _named("--puncture"):
            r = puncture(mesh, vertex=v, rings=repairs.puncture_rings)
        info["punctured"] = {"vertex": int(origin[v]), "rings": repairs.puncture_rings,
                             "removed_vertices": mesh.n_vertices - r.mesh.n_vertices,
                             "removed_faces": mesh.n_faces - r.mesh.n_faces,
                             "kept_vertices": origin[r.kept_vertices].tolist()
                             if r.kept_vertices.size <= 64 else None}
        say(f"punctured at vertex {info['punctured']['vertex']}: removed "
            f"{info['punctured']['removed_faces']} faces")
        subset(r.kept_vertices, r.kept_faces)
        mesh = r.mesh
    if repairs.seam is not None:
        path = np.asarray(repairs.seam, dtype=np.int64)
        outside = path[(path < 0) | (path >= n_input)]
        if outside.size:
            _current(int(outside[0]), where, "--seam")
        now = where[path]
        if (now < 0).any():
            _current(int(path[now < 0][0]), where, "--seam")
        with _named("--seam"):
            r = cut_seam(mesh, now)
        info["seam"] = {"vertices": int(path.size),
                        "added_vertices": r.mesh.n_vertices - mesh.n_vertices,
                        "boundary_vertices": int(2 * (path.size - 1))}
        say(f"cut along a seam of {path.size - 1} edges")
        origin = np.concatenate([origin, np.full(r.mesh.n_vertices - mesh.n_vertices, -1)])
        mesh = r.mesh
    return RepairedInput(mesh, info, origin, face_origin)
