"""Topology and geometry checks: ``is_*`` predicates and ``require_*`` validators.

Every public entry point that needs a disk calls :func:`require_disk` before any
numerical work. Messages follow ``<expected>, <found>, <first indices>; <what to do>``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components as _cc

from bemap._typing import IndexArray
from bemap.errors import (
    DegenerateMeshError,
    InvalidMeshArrayError,
    MeshError,
    MultipleBoundariesError,
    NonManifoldError,
    NotADiskError,
    NotWellConditionedError,
    OrientationError,
    UnreferencedVerticesError,
)
from bemap.mesh.core import TriMesh, unit_scaled
from bemap.mesh.topology import boundary_loops, connected_components, vertex_fan_counts
from bemap.mesh.weld import weld_candidates

__all__ = [
    "WellConditioning",
    "find_degenerate_faces",
    "is_disk",
    "require_disk",
    "require_manifold",
    "require_referenced",
    "require_well_conditioned",
    "well_conditioning",
]


def _first(idx: np.ndarray, k: int = 5) -> list[int]:
    return np.asarray(idx).ravel()[:k].tolist()


def find_degenerate_faces(mesh: TriMesh, *, area_tol: float = 1e-12) -> IndexArray:
    """Faces whose area is at most ``area_tol`` times the mean face area.

    Scale-free: a surface in any unit (1e-300 to 1e300) is judged as the same surface
    at unit size (`bemap.mesh.core.unit_scaled`).

    Returns
    -------
    faces : (k,) int array
    """
    double_area = unit_scaled(mesh).double_areas
    mean = double_area.mean()
    if mean == 0.0:
        return np.arange(mesh.n_faces, dtype=np.int64)
    return np.flatnonzero(double_area <= area_tol * mean).astype(np.int64)


def require_manifold(mesh: TriMesh, *, area_tol: float = 1e-12) -> None:
    """Check that `mesh` is a clean oriented 2-manifold surface (with or without boundary).

    Checks, in order: duplicate faces, unreferenced vertices, zero-area faces,
    non-manifold edges, inconsistent orientation and pinched (non-manifold) vertices.

    Raises
    ------
    InvalidMeshArrayError
        Duplicate faces.
    UnreferencedVerticesError
        Vertices in no face (use `remove_unreferenced`).
    DegenerateMeshError
        Faces of (near) zero area.
    NonManifoldError
        Edges with more than two faces, or vertices with several face fans.
    OrientationError
        Two faces traverse a shared edge in the same direction.
    """
    _check_distinct_faces(mesh)
    _require_manifold_but_duplicates(mesh, area_tol)


def _check_distinct_faces(mesh: TriMesh) -> None:
    S = np.sort(mesh.faces, axis=1)
    order = np.lexsort((S[:, 2], S[:, 1], S[:, 0]))
    same = (S[order[1:]] == S[order[:-1]]).all(axis=1)
    if same.any():
        bad = np.unique(np.concatenate([order[1:][same], order[:-1][same]]))
        raise InvalidMeshArrayError(
            f"expected distinct faces, found {int(same.sum())} duplicate faces, first: "
            f"{_first(bad)}; remove the duplicates", faces=bad)


def require_referenced(mesh: TriMesh) -> None:
    """Check that every vertex lies in a face.

    Raises
    ------
    UnreferencedVerticesError
        The vertices in no face (use `remove_unreferenced`).
    """
    unref = np.flatnonzero(mesh.vertex_face_counts == 0)
    if unref.size:
        raise UnreferencedVerticesError(
            f"expected every vertex in a face, found {unref.size} unreferenced vertices, "
            f"first: {_first(unref)}; remove them explicitly (--remove-unreferenced, "
            "bemap.mesh.remove_unreferenced)", vertices=unref)


def _require_manifold_but_duplicates(mesh: TriMesh, area_tol: float) -> None:
    require_referenced(mesh)
    degen = find_degenerate_faces(mesh, area_tol=area_tol)
    if degen.size:
        raise DegenerateMeshError(
            f"expected faces of positive area, found {degen.size} faces with (near) zero area "
            f"(<= {area_tol:g} x mean), first: {_first(degen)}; remove or repair them first",
            faces=degen)
    many = np.flatnonzero(mesh.edge_face_counts > 2)
    if many.size:
        E = mesh.edges[many]
        raise NonManifoldError(
            f"mesh is not edge-manifold: expected at most two faces per edge, found "
            f"{many.size} edges with more, first: {E[:3].tolist()}; cut the mesh there into "
            "sheets (--split-nonmanifold, bemap.split_nonmanifold), or remove the extra faces",
            edges=E)
    H = mesh.halfedges
    # on a manifold edge with two faces, exactly one halfedge runs from the smaller index
    forward = np.bincount(mesh.halfedge_edges, weights=H[:, 0] < H[:, 1],
                          minlength=len(mesh.edges))
    bad = (mesh.edge_face_counts == 2) & (forward != 1)
    if bad.any():
        E = mesh.edges[bad]
        raise OrientationError(
            f"expected consistently oriented faces, found {len(E)} edges traversed twice in "
            f"the same direction, first: {E[:3].tolist()}; reorient the faces (the surface "
            "may be non-orientable)", edges=E)
    fans = vertex_fan_counts(mesh)
    pinched = np.flatnonzero(fans > 1)
    if pinched.size:
        raise NonManifoldError(
            f"mesh is not vertex-manifold: expected one face fan per vertex, found "
            f"{pinched.size} pinched vertices, first: {_first(pinched)}; "
            f"{_weld_hint(mesh) or _SPLIT}", vertices=pinched)


_KEEP_ONE = ("keep one (--keep-largest or --component K; bemap.keep_largest) or map each to its "
             "own disk (--islands)")
_SPLIT = "split the mesh there (--split-nonmanifold, bemap.split_nonmanifold)"
_FILL = "fill the holes (--fill-holes, bemap.mesh.fill_holes) or cut the mesh to a disk"


def _weld_hint(mesh: TriMesh) -> str:
    """Advice to weld when the surface is cut along coincident edges (else "")."""
    k = weld_candidates(mesh)
    if not k:
        return ""
    return (f"{k} vertices lie on open edges that coincide with other open edges (a surface "
            "split at UV seams or sharp edges, as Blender's PLY and glTF exports are): weld "
            "them first (--weld, bemap.weld)")


def require_disk(mesh: TriMesh, *, area_tol: float = 1e-12) -> IndexArray:
    """Check that `mesh` is a topological disk and return its boundary loop.

    Parameters
    ----------
    mesh : TriMesh
    area_tol : float, optional
        Faces of area at most ``area_tol`` times the mean are degenerate.

    Returns
    -------
    boundary : (b,) int array
        The single boundary loop, oriented consistently with the faces.

    Raises
    ------
    MeshError
        Any error of `require_manifold`.
    NotADiskError
        Several components, closed surface, or handles.
    MultipleBoundariesError
        More than one boundary loop.

    Examples
    --------
    >>> m = TriMesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]])
    >>> require_disk(m).tolist()
    [0, 1, 2, 3]
    """
    try:
        return _require_disk_but_duplicates(mesh, area_tol)
    except MeshError:
        # Two copies of a face always fail some later check (an edge with 3+ faces or
        # traversed twice the same way, a pinched vertex, or a closed two-face
        # component), so the sort that finds them runs only then, and its message,
        # which names the cause, comes first as in `require_manifold`.
        _check_distinct_faces(mesh)
        raise


def _require_disk_but_duplicates(mesh: TriMesh, area_tol: float) -> IndexArray:
    _require_manifold_but_duplicates(mesh, area_tol)
    count, labels = connected_components(mesh)
    if count > 1:
        sizes = np.bincount(labels)
        raise NotADiskError(
            f"expected one connected component, found {count} with {sizes[:6].tolist()} faces "
            f"(components 0..{count - 1} in file order); "
            f"{_weld_hint(mesh) or _KEEP_ONE}",
            components=labels)
    loops = boundary_loops(mesh)
    if not loops:
        raise NotADiskError(
            "expected an open surface, found a closed one (no boundary loop); open it first: "
            "--puncture [VERTEX] or --seam FILE on the command line, bemap.puncture(mesh) or "
            "bemap.cut_seam in Python (a genus-0 surface)")
    if len(loops) > 1:
        loop_sizes = [len(loop) for loop in loops]
        raise MultipleBoundariesError(
            f"expected one boundary loop, found {len(loops)} with {loop_sizes[:8]} vertices; "
            f"{_weld_hint(mesh) or _FILL}",
            loops=loops)
    chi = mesh.euler_characteristic
    if chi != 1:
        genus = (2 - chi - 1) // 2
        raise NotADiskError(
            f"expected a disk (Euler characteristic 1), found one boundary loop but Euler "
            f"characteristic {chi}: the surface has {genus} handle(s); cut the handles first")
    return loops[0]


def is_disk(mesh: TriMesh) -> bool:
    """True if `require_disk` passes; never raises on topology."""
    try:
        require_disk(mesh)
    except MeshError:
        return False
    return True


@dataclass(frozen=True)
class WellConditioning:
    """Which parts of the paper's Definition 3.1 a disk satisfies.

    Attributes
    ----------
    ears : (k,) int array
        Boundary vertices with no interior neighbour (condition ii); each such
        vertex is the tip of a leaf face.
    interior_components : int
        Connected components of the interior-vertex subgraph (condition i needs 1).
    n_interior, n_boundary : int
        Condition iii needs both >= 3.
    """

    ears: IndexArray
    interior_components: int
    n_interior: int
    n_boundary: int

    @property
    def ok(self) -> bool:
        return (self.ears.size == 0 and self.interior_components == 1
                and self.n_interior >= 3 and self.n_boundary >= 3)


def well_conditioning(mesh: TriMesh, boundary: IndexArray) -> WellConditioning:
    """Evaluate Definition 3.1 on a disk with boundary loop `boundary` (trusted)."""
    n = mesh.n_vertices
    is_b = np.zeros(n, dtype=bool)
    is_b[boundary] = True
    E = mesh.edges
    bi = is_b[E[:, 0]] != is_b[E[:, 1]]
    has_interior_nb = np.zeros(n, dtype=bool)
    has_interior_nb[E[bi][is_b[E[bi]]]] = True
    ears = np.flatnonzero(is_b & ~has_interior_nb).astype(np.int64)
    interior = np.flatnonzero(~is_b)
    ii = ~is_b[E[:, 0]] & ~is_b[E[:, 1]]
    if interior.size:
        pos = np.full(n, -1)
        pos[interior] = np.arange(interior.size)
        Eii = pos[E[ii]]
        A = sp.coo_array((np.ones(len(Eii)), (Eii[:, 0], Eii[:, 1])),
                         shape=(interior.size, interior.size))
        comps = int(_cc(sp.csr_array(A), directed=False)[0])
    else:
        comps = 0
    return WellConditioning(ears=ears, interior_components=comps,
                            n_interior=int(interior.size), n_boundary=int(boundary.size))


def require_well_conditioned(mesh: TriMesh, boundary: IndexArray, *,
                             allow_ears: bool = False) -> WellConditioning:
    """Raise unless the disk satisfies Definition 3.1 (ears may be allowed).

    Raises
    ------
    NotWellConditionedError
        Too few interior or boundary vertices, a disconnected interior, or
        (unless `allow_ears`) boundary vertices with no interior neighbour.
    """
    wc = well_conditioning(mesh, boundary)
    if wc.n_interior < 3 or wc.n_boundary < 3:
        raise NotWellConditionedError(
            f"expected at least 3 interior and 3 boundary vertices (Definition 3.1 iii), found "
            f"{wc.n_interior} interior and {wc.n_boundary} boundary; refine the mesh")
    if wc.interior_components != 1:
        raise NotWellConditionedError(
            f"expected the interior vertices to form one connected graph (Definition 3.1 i), "
            f"found {wc.interior_components} pieces; the mesh has a bottleneck of boundary "
            "edges: split it or refine the faces across the bottleneck")
    if wc.ears.size and not allow_ears:
        raise NotWellConditionedError(
            f"expected every boundary vertex to have an interior neighbour (Definition 3.1 ii), "
            f"found {wc.ears.size} ear vertices in a single boundary face, first: "
            f"{_first(wc.ears)}; remove them explicitly (bemap.remove_ears; --remove-ears on "
            "param and remesh)",
            vertices=wc.ears)
    return wc
