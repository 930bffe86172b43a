"""Explicit repairs for meshes as tools export them: welding split vertices, keeping parts.

Blender's PLY and glTF exporters (and most game-engine formats) give every UV-seam and
sharp-edge corner its own vertex, so the surface arrives cut into pieces along those
edges. `weld` stitches them back; `keep_largest` and `keep_component` keep one loose part
(Suzanne's head without its eyes). Nothing here runs unless asked for.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components as _cc

from bemap._typing import FloatArray, IndexArray
from bemap.mesh.core import TriMesh
from bemap.mesh.repair import Repaired, keep_faces
from bemap.mesh.topology import connected_components

__all__ = [
    "WELD_TOLERANCE",
    "Welded",
    "keep_component",
    "keep_largest",
    "may_have_near_pairs",
    "merge_pairs",
    "near_groups",
    "split_nonmanifold",
    "weld",
    "weld_candidates",
]

#: the default weld distance, as a fraction of the mesh's bounding-box diagonal
WELD_TOLERANCE = 1e-6


@dataclass(frozen=True)
class Welded(Repaired):
    """A welded mesh and the maps between its vertices and the input's.

    Attributes
    ----------
    mesh : TriMesh
        The welded surface: one vertex per merged group, in the order of each group's
        first input vertex; every input face, in order.
    kept_vertices : (n',) int array
        Input index of every output vertex (its group's first input vertex).
    kept_faces : (m,) int array
        ``arange(m)``: no face is removed.
    vertex_map : (n,) int array
        Output index of every input vertex: ``uv[vertex_map]`` is a map of the welded
        surface on the input's own vertices.
    merged : int
        Input vertices merged into another (``n - n'``).
    point_contacts : int
        Vertices that coincide with another but share no edge with it (two parts
        touching at a point, as Suzanne's eyes touch her head): left apart.
    tolerance : float
        The weld distance used, in mesh units.
    """

    vertex_map: IndexArray
    merged: int
    point_contacts: int
    tolerance: float


def merge_pairs(n: int, pairs: np.ndarray) -> tuple[IndexArray, IndexArray]:
    """Groups of the indices 0..n-1 that `pairs` join (transitively).

    Parameters
    ----------
    n : int
    pairs : (p, 2) int array

    Returns
    -------
    label : (n,) int array
        Each index's group, groups numbered in the order of their smallest member.
    first : (k,) int array
        Each group's smallest member (increasing).

    Examples
    --------
    >>> label, first = merge_pairs(5, np.array([[3, 1], [4, 3]]))
    >>> label.tolist(), first.tolist()
    ([0, 1, 2, 1, 1], [0, 1, 2])
    """
    if not len(pairs):
        return np.arange(n, dtype=np.int64), np.arange(n, dtype=np.int64)
    A = sp.coo_array((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    k, group = _cc(A, directed=False)
    first = np.full(k, n, dtype=np.int64)
    np.minimum.at(first, group, np.arange(n))
    order = np.argsort(first, kind="stable")
    rank = np.empty(k, dtype=np.int64)
    rank[order] = np.arange(k)
    return rank[group].astype(np.int64), first[order]


def near_groups(points: FloatArray, tol: float) -> tuple[IndexArray, IndexArray]:
    """`merge_pairs` of the points within `tol` of each other (one k-d tree).

    Parameters
    ----------
    points : (n, d) float array
    tol : float

    Returns
    -------
    label, first : (n,), (k,) int arrays
        As `merge_pairs`.
    """
    from scipy.spatial import cKDTree  # here, not at import: `import bemap` stays light

    pairs = cKDTree(points).query_pairs(tol, output_type="ndarray")
    return merge_pairs(len(points), pairs)


def may_have_near_pairs(points: FloatArray, tol: float) -> bool:
    """False only when no two of `points` (n, d) are within `tol` of each other.

    Cells of side ``2 tol`` in the ``2^d`` grids shifted by 0 or `tol` along each axis:
    two points within `tol` (so within `tol` along every axis) share a cell in at least
    one grid, as the two grids' cell walls along an axis are `tol` apart. Sorting the cell
    keys finds any shared cell; True (maybe) also when the keys would not fit an integer.
    """
    P = np.asarray(points, dtype=np.float64)
    n, d = P.shape
    if n < 2:
        return False
    if not tol > 0:
        return True
    scaled = P / (2.0 * tol)
    if not np.isfinite(scaled).all() or np.abs(scaled).max() > 2.0 ** 52:
        return True
    for shift in range(2 ** d):
        offset = np.array([(shift >> a) & 1 for a in range(d)]) * 0.5
        if _shares_a_cell(np.floor(scaled + offset).astype(np.int64)):
            return True
    return False


def _shares_a_cell(keys: IndexArray) -> bool:
    """Whether two rows of the (n, d) integer cell keys are equal: one sort of the keys
    packed into one integer per row where they fit (8-10x faster than a lexsort of the
    columns at a million points), else a lexsort."""
    low = keys.min(axis=0)
    span = keys.max(axis=0) - low + 1
    if float(np.prod(span.astype(np.float64))) < 2.0 ** 62:
        stride = np.cumprod(np.concatenate([[1], span[:0:-1]]))[::-1]
        packed = np.sort((keys - low) @ stride)
        return bool((packed[1:] == packed[:-1]).any())
    k = keys[np.lexsort(keys.T[::-1])]
    return bool((k[1:] == k[:-1]).all(axis=1).any())


def _position_classes(mesh: TriMesh, tol: float) -> IndexArray:
    """(n,) label per vertex: vertices within `tol` of each other (transitively) share one."""
    return near_groups(mesh.vertices, tol)[0]


def _stitch_pairs(mesh: TriMesh, cls: IndexArray) -> np.ndarray:
    """(k, 2) vertex pairs to merge: the ends of open edges that coincide with another
    open edge run the other way (the two sides of a cut), one pair per end."""
    H = mesh.boundary_halfedges
    a, b = cls[H[:, 0]], cls[H[:, 1]]
    keep = a != b
    H, a, b = H[keep], a[keep], b[keep]
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    order = np.lexsort((hi, lo))
    lo, hi, H, fwd = lo[order], hi[order], H[order], (a <= b)[order]
    start = np.ones(len(lo), dtype=bool)
    start[1:] = (lo[1:] != lo[:-1]) | (hi[1:] != hi[:-1])
    group = np.cumsum(start) - 1
    size = np.bincount(group)
    first = np.flatnonzero(start)
    # exactly two open edges over one segment, opposite directions: the sides of a cut
    two = first[(size == 2)]
    two = two[fwd[two] != fwd[two + 1]]
    e1, e2 = H[two], H[two + 1]
    return np.concatenate([np.column_stack([e1[:, 0], e2[:, 1]]),
                           np.column_stack([e1[:, 1], e2[:, 0]])])


def _default_tolerance(mesh: TriMesh) -> float:
    diag = float(np.linalg.norm(np.ptp(mesh.vertices, axis=0)))
    return WELD_TOLERANCE * diag


def weld(mesh: TriMesh, *, tolerance: float | None = None) -> Welded:
    """Stitch a surface cut along coincident open edges (UV seams, split normals) back together.

    Two open (boundary) edges whose ends lie within `tolerance` of each other and that
    run in opposite directions are the two sides of one cut: their end vertices are
    merged. Vertices that merely coincide, sharing no such edge, are left apart: a
    point where two parts touch is not a seam, and merging it would pinch the surface.

    Parameters
    ----------
    mesh : TriMesh
    tolerance : float, optional
        The largest distance between two vertices that are one, in mesh units
        (default: `WELD_TOLERANCE` times the bounding-box diagonal).

    Returns
    -------
    Welded
        The welded mesh and the vertex maps both ways.

    Raises
    ------
    ValueError
        A negative or non-finite `tolerance`, or one so large that the merge would
        collapse faces (their count and the first is named).

    Examples
    --------
    Two triangles of a square, exported as separate pieces (six vertices):

    >>> V = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 0, 0], [1, 1, 0], [0, 1, 0]]
    >>> w = weld(TriMesh(V, [[0, 1, 2], [3, 4, 5]]))
    >>> w.mesh.n_vertices, w.merged, w.mesh.faces.tolist(), w.vertex_map.tolist()
    (4, 2, [[0, 1, 2], [0, 2, 3]], [0, 1, 2, 0, 2, 3])
    """
    if tolerance is None:
        tolerance = _default_tolerance(mesh)
    if isinstance(tolerance, bool) or not np.isfinite(tolerance) or tolerance < 0:
        raise ValueError(f"the weld tolerance must be a finite distance >= 0, got {tolerance!r}")
    n = mesh.n_vertices
    cls = _position_classes(mesh, float(tolerance))
    vertex_map, kept = merge_pairs(n, _stitch_pairs(mesh, cls))
    F = vertex_map[mesh.faces]
    collapsed = np.flatnonzero((F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 0] == F[:, 2]))
    if collapsed.size:
        raise ValueError(f"a weld within {tolerance:.3g} would collapse {collapsed.size} faces, "
                         f"first face {int(collapsed[0])}: use a smaller tolerance")
    # output vertices that still coincide with another one: parts touching at a point
    apart = np.bincount(cls[kept], minlength=n)
    contacts = int(apart[apart > 1].sum())
    return Welded(TriMesh(mesh.vertices[kept], F), kept, np.arange(mesh.n_faces, dtype=np.int64),
                  vertex_map, n - kept.size, contacts, float(tolerance))


def weld_candidates(mesh: TriMesh) -> int:
    """How many vertices `weld` (default tolerance) would merge: 0 for a mesh with no cuts.

    Cheap enough for an error message (one k-d tree over the vertices).

    Examples
    --------
    >>> V = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 0, 0], [1, 1, 0], [0, 1, 0]]
    >>> weld_candidates(TriMesh(V, [[0, 1, 2], [3, 4, 5]]))
    2
    """
    tol = _default_tolerance(mesh)
    if not may_have_near_pairs(mesh.vertices, tol):
        return 0   # the common case, without the k-d tree (and SciPy's spatial import)
    cls = _position_classes(mesh, tol)
    if len(np.unique(cls)) == mesh.n_vertices:
        return 0
    return mesh.n_vertices - merge_pairs(mesh.n_vertices, _stitch_pairs(mesh, cls))[1].size


def keep_component(mesh: TriMesh, component: int) -> Repaired:
    """Keep one connected part (faces joined through shared vertices), in order.

    Parts are numbered by their first face in the file, as
    `bemap.mesh.connected_components` numbers them (and as bemap's errors list them).

    Parameters
    ----------
    mesh : TriMesh
    component : int
        The part to keep, ``0 <= component < count``.

    Returns
    -------
    Repaired
        ``kept_vertices`` and ``kept_faces`` map the part back to the input.

    Raises
    ------
    ValueError
        A `component` out of range (the parts and their face counts are named).

    Examples
    --------
    >>> m = TriMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 0, 0], [6, 0, 0], [5, 1, 0]],
    ...             [[0, 1, 2], [3, 4, 5]])
    >>> keep_component(m, 1).kept_vertices.tolist()
    [3, 4, 5]
    """
    count, labels = connected_components(mesh)
    if isinstance(component, bool) or not isinstance(component, int | np.integer) \
            or not 0 <= component < count:
        sizes = np.bincount(labels).tolist()
        raise ValueError(f"expected a component in 0..{count - 1} (the mesh has {count}, with "
                         f"{sizes[:8]} faces), got {component!r}")
    return keep_faces(mesh, labels == component)


def keep_largest(mesh: TriMesh) -> Repaired:
    """Keep the connected part with the most faces (the first such part on a tie).

    Examples
    --------
    >>> m = TriMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 0, 0], [6, 0, 0], [5, 1, 0],
    ...              [6, 1, 0]], [[0, 1, 2], [3, 4, 5], [4, 6, 5]])
    >>> keep_largest(m).kept_faces.tolist()
    [1, 2]
    """
    _, labels = connected_components(mesh)
    return keep_faces(mesh, labels == int(np.argmax(np.bincount(labels))))


def split_nonmanifold(mesh: TriMesh) -> Repaired:
    """Cut a surface at its non-manifold edges and vertices into manifold sheets.

    Two faces stay joined across an edge only where that edge has exactly those two faces
    and they run it in opposite directions (a manifold, consistently oriented edge). Each
    vertex is then split into one copy per fan of faces joined that way: a fin's third
    face, two sheets that share an edge or touch at a point, and faces oriented against
    their neighbours come apart; a manifold surface is returned as it is.

    Returns
    -------
    Repaired
        ``kept_vertices``: the input vertex of every output vertex (a split vertex
        appears once per copy, the copies in input order); every face is kept, in order.

    Examples
    --------
    Three triangles on one edge (a fin) become three sheets of one triangle each:

    >>> V = [[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, -1, 0], [0.5, 0, 1]]
    >>> r = split_nonmanifold(TriMesh(V, [[0, 1, 2], [1, 0, 3], [0, 1, 4]]))
    >>> r.mesh.n_vertices, r.kept_vertices.tolist()
    (9, [0, 0, 0, 1, 1, 1, 2, 3, 4])
    """
    m = mesh.n_faces
    H = mesh.halfedges
    he = mesh.halfedge_edges
    count = mesh.edge_face_counts
    order = mesh.halfedge_order                      # the halfedges of one edge adjacent
    two = count[he[order]] == 2
    first = np.flatnonzero(two & np.r_[True, he[order][1:] != he[order][:-1]])
    a, b = order[first], order[first + 1]
    opposite = H[a, 0] == H[b, 1]
    a, b = a[opposite], b[opposite]
    nxt = lambda h: 3 * (h // 3) + (h % 3 + 1) % 3    # noqa: E731 - the next corner
    # corner h is where halfedge h starts: a starts at v and b ends there, and vice versa
    rows = np.concatenate([a, nxt(a)])
    cols = np.concatenate([nxt(b), b])
    n_c = 3 * m
    A = sp.coo_array((np.ones(len(rows)), (rows, cols)), shape=(n_c, n_c))
    k, fan = _cc(A, directed=False)
    lead = np.full(k, n_c, dtype=np.int64)          # each fan's first corner
    np.minimum.at(lead, fan, np.arange(n_c))
    key = mesh.faces.ravel().astype(np.int64) * n_c + lead[fan]
    uniq, inverse = np.unique(key, return_inverse=True)
    kept = (uniq // n_c).astype(np.int64)
    return Repaired(TriMesh(mesh.vertices[kept], inverse.reshape(-1, 3)), kept,
                    np.arange(m, dtype=np.int64))
