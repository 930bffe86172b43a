"""Explicit, opt-in repairs. Nothing in bemap calls these silently."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from bemap._typing import IndexArray
from bemap.mesh.core import TriMesh

__all__ = [
    "UP_AXES",
    "Repaired",
    "cut_seam",
    "default_puncture_vertex",
    "keep_faces",
    "puncture",
    "remove_ears",
    "remove_unreferenced",
    "split_along_path",
]


@dataclass(frozen=True)
class Repaired:
    """A repaired mesh with the maps back to the input.

    Attributes
    ----------
    mesh : TriMesh
    kept_vertices : (n',) int array
        Input index of every output vertex (order is kept).
    kept_faces : (m',) int array
        Input index of every output face (order is kept).
    """

    mesh: TriMesh
    kept_vertices: IndexArray
    kept_faces: IndexArray


def keep_faces(mesh: TriMesh, keep: np.ndarray) -> Repaired:
    """The faces where `keep` is True, with the vertices they use, both in input order.

    Parameters
    ----------
    mesh : TriMesh
    keep : (m,) bool array

    Returns
    -------
    Repaired

    Examples
    --------
    >>> m = TriMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], [[0, 1, 2], [1, 3, 2]])
    >>> keep_faces(m, np.array([False, True])).kept_vertices.tolist()
    [1, 2, 3]
    """
    mask = np.asarray(keep, dtype=bool)
    F = mesh.faces[mask]
    used = np.zeros(mesh.n_vertices, dtype=bool)
    used[F.ravel()] = True
    kept = np.flatnonzero(used)
    new_index = np.full(mesh.n_vertices, -1, dtype=np.int64)
    new_index[kept] = np.arange(kept.size)
    return Repaired(TriMesh(mesh.vertices[kept], new_index[F]), kept.astype(np.int64),
                    np.flatnonzero(mask).astype(np.int64))


def remove_unreferenced(mesh: TriMesh) -> Repaired:
    """Drop vertices that belong to no face, keeping the order of the others.

    Examples
    --------
    >>> m = TriMesh([[0, 0, 0], [9, 9, 9], [1, 0, 0], [0, 1, 0]], [[0, 2, 3]])
    >>> r = remove_unreferenced(m)
    >>> r.mesh.n_vertices, r.kept_vertices.tolist()
    (3, [0, 2, 3])
    """
    return keep_faces(mesh, np.ones(mesh.n_faces, dtype=bool))


def remove_ears(mesh: TriMesh) -> Repaired:
    """Remove leaf faces whose tip vertex lies in that face only (Definition 3.1 ii).

    Repeats until no such face is left; order of the remaining vertices and
    faces is kept.

    Examples
    --------
    >>> t = np.linspace(0, 2 * np.pi, 7)[:-1]
    >>> hexagon = np.column_stack([np.cos(t), np.sin(t), 0 * t])
    >>> V = np.vstack([[0, 0, 0], hexagon, [[1.2, 0.8, 0]]])
    >>> fan = [[0, 1 + i, 1 + (i + 1) % 6] for i in range(6)]
    >>> m = TriMesh(V, fan + [[2, 1, 7]])          # face 6 is an ear at vertex 7
    >>> r = remove_ears(m)
    >>> r.kept_faces.tolist(), r.mesh.n_vertices
    ([0, 1, 2, 3, 4, 5], 7)
    """
    keep = np.ones(mesh.n_faces, dtype=bool)
    F = mesh.faces
    while True:
        counts = np.bincount(F[keep].ravel(), minlength=mesh.n_vertices)
        leaf = keep & (counts[F] == 1).any(axis=1)
        if not leaf.any() or leaf.sum() == keep.sum():
            break
        keep &= ~leaf
    return keep_faces(mesh, keep)


#: the ``up`` choices of `default_puncture_vertex` (``auto``: the surface's longest axis)
UP_AXES = ("y", "z", "x", "-y", "-z", "-x", "auto")


def default_puncture_vertex(mesh: TriMesh, *, up: str = "y") -> int:
    """The vertex `puncture` removes when none is named: the lowest one along `up`.

    Scanned heads and avatars are y-up (glTF, Blender's glTF exports and most scanners),
    so the default is the bottom of the neck, the point whose neighbourhood a disk map
    stretches most and a face application needs least. Z-up files (Blender's own axes,
    STL and most CAD exports) want ``up="z"``. ``up="auto"`` takes the surface's longest
    principal axis and the end of it farther from the centroid (the tip of a limb).

    Examples
    --------
    >>> m = TriMesh([[0, 0, 0], [1, 0, 5], [0, 2, 1]], [[0, 1, 2]])
    >>> default_puncture_vertex(m), default_puncture_vertex(m, up="z"), \\
    ...     default_puncture_vertex(m, up="-z"), default_puncture_vertex(m, up="auto")
    (0, 0, 1, 1)
    """
    if up not in UP_AXES:
        raise ValueError(f"up must be one of {', '.join(UP_AXES)}, got {up!r}")
    V = mesh.vertices
    if up == "auto":
        c = V.mean(axis=0)
        axis = np.linalg.svd(V - c, full_matrices=False)[2][0]
        h = (V - c) @ axis
        return int(np.argmin(h)) if -h.min() >= h.max() else int(np.argmax(h))
    sign = -1.0 if up.startswith("-") else 1.0
    return int(np.argmin(sign * V[:, "xyz".index(up[-1])]))


def _require_sphere(mesh: TriMesh, what: str) -> None:
    """A closed, connected, genus-0 manifold, or NotADiskError saying which it is not."""
    from bemap.errors import NotADiskError
    from bemap.mesh.checks import require_manifold
    from bemap.mesh.topology import connected_components

    if np.any(mesh.edge_face_counts == 1):
        raise NotADiskError(f"expected a closed surface to {what}, found one with a boundary "
                            "already; map it as it is (or --fill-holes)")
    require_manifold(mesh)
    n_comp, _ = connected_components(mesh)
    chi = mesh.euler_characteristic
    if n_comp != 1 or chi != 2:
        raise NotADiskError(f"expected a closed surface of genus 0 (one component, Euler "
                            f"characteristic 2), found {n_comp} component(s) with "
                            f"characteristic {chi}; a {what} opens a sphere, not a torus: "
                            "cut the handles first")


def puncture(mesh: TriMesh, *, vertex: int | None = None, rings: int = 1, up: str = "y"
             ) -> Repaired:
    """Open a closed genus-0 surface into a disk: remove the faces within `rings` rings of
    `vertex` (and the vertices left in no face), keeping the order of all the others.

    A disk map of the result sends the hole's rim to the unit circle: the surface
    near the puncture is the most distorted part of the map, so puncture where the
    map matters least (the default is `default_puncture_vertex`).

    Parameters
    ----------
    mesh : TriMesh
        A closed, connected surface of genus 0 (Euler characteristic 2).
    vertex : int, optional
        The vertex to cut out (default: `default_puncture_vertex`).
    rings : int, optional
        How many rings of faces around it to remove (1: its own fan).
    up : str, optional
        Without a `vertex`: the axis whose lowest vertex is cut out
        (`default_puncture_vertex`).

    Returns
    -------
    Repaired
        ``kept_vertices`` maps the output's vertices back to the input's.

    Raises
    ------
    NotADiskError
        If `mesh` has a boundary already, several components or handles, or the
        removed faces do not leave a disk (`require_disk`'s message says why).
    ValueError
        A bad `vertex` or `rings`.

    Examples
    --------
    >>> import numpy as np
    >>> V = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0], [0, 0, -1.0]])
    >>> F = [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1], [5, 2, 1], [5, 3, 2], [5, 4, 3],
    ...      [5, 1, 4]]
    >>> r = puncture(TriMesh(V, F), vertex=5)        # an octahedron open at its bottom
    >>> r.mesh.n_vertices, r.mesh.n_faces, r.kept_vertices.tolist()
    (5, 4, [0, 1, 2, 3, 4])
    """
    from bemap.errors import NotADiskError
    from bemap.mesh.checks import require_disk

    if isinstance(rings, bool) or not isinstance(rings, int | np.integer) or rings < 1:
        raise ValueError(f"rings must be an integer >= 1, got {rings!r}")
    if vertex is None:
        vertex = default_puncture_vertex(mesh, up=up)
    if isinstance(vertex, bool) or not isinstance(vertex, int | np.integer) \
            or not 0 <= vertex < mesh.n_vertices:
        raise ValueError(f"vertex must be a vertex index in [0, {mesh.n_vertices}), got "
                         f"{vertex!r}")
    _require_sphere(mesh, "puncture")
    near = np.zeros(mesh.n_vertices, dtype=bool)
    near[int(vertex)] = True
    E = mesh.edges
    for _ in range(rings - 1):   # stops once the rings cover the surface
        hit = near[E[:, 0]] | near[E[:, 1]]
        grown = near.copy()
        grown[E[hit].ravel()] = True
        if grown.sum() == near.sum():
            break
        near = grown
    remove = np.asarray(near[mesh.faces].any(axis=1), dtype=bool)
    if remove.all():
        raise NotADiskError(f"a puncture of {rings} rings at vertex {vertex} removes every "
                            "face; use fewer rings")
    out = keep_faces(mesh, ~remove)
    require_disk(out.mesh)
    return out


def cut_seam(mesh: TriMesh, seam: ArrayLike) -> Repaired:
    """Open a closed genus-0 surface into a disk along a seam: a path of its edges.

    The surface is cut along the path: every vertex strictly inside it is split in
    two, the copy taking the faces on the path's right (its faces are oriented
    counter-clockwise seen from outside, and the path runs from ``seam[0]`` to
    ``seam[-1]``). The two ends stay single. The cut surface is a disk whose boundary
    runs along the path and back: where the seam is, a disk map has its boundary, as
    a UV seam. Nothing is removed: unlike `puncture`, every face is kept.

    Parameters
    ----------
    mesh : TriMesh
        A closed, connected manifold surface of genus 0 (Euler characteristic 2).
    seam : (k,) int array-like
        Distinct vertices, each joined to the next by an edge of `mesh`; k >= 3 (the
        boundary of the disk then has ``2 (k - 1)`` vertices).

    Returns
    -------
    Repaired
        The input's vertices in order, then one copy of each of ``seam[1:-1]``, in
        path order; ``kept_vertices`` gives the input vertex of every output vertex
        (``seam[1:-1]`` for the copies), ``kept_faces`` is every face, in order.

    Raises
    ------
    NotADiskError
        If `mesh` has a boundary already, several components or handles.
    MeshError
        If `mesh` is not a manifold (`require_manifold`).
    ValueError
        A seam that is too short, repeats a vertex, leaves the mesh, or steps
        between vertices that share no edge.

    Examples
    --------
    >>> import numpy as np
    >>> V = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0], [0, 0, -1.0]])
    >>> F = [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1], [5, 2, 1], [5, 3, 2], [5, 4, 3],
    ...      [5, 1, 4]]
    >>> r = cut_seam(TriMesh(V, F), [0, 1, 5])       # an octahedron cut pole to pole
    >>> r.mesh.n_vertices, r.mesh.n_faces, r.kept_vertices.tolist()
    (7, 8, [0, 1, 2, 3, 4, 5, 1])
    """
    from bemap.mesh.checks import require_disk

    path = _vertex_path(seam, mesh.n_vertices, "seam")
    _require_sphere(mesh, "cut")
    out = _split(mesh, path, "seam")
    require_disk(out.mesh)
    return out


def _vertex_path(path: ArrayLike, n: int, name: str) -> IndexArray:
    """`path` as distinct vertex indices of an n-vertex mesh, at least 3, or a ValueError
    naming it as `name`."""
    out = np.asarray(path)
    if out.ndim != 1 or out.size < 3 or (out.size and out.dtype.kind not in "iu"):
        raise ValueError(f"a {name} is a list of at least 3 vertex indices (2 edges), got "
                         f"{out.tolist() if out.size <= 8 else out.shape}")
    out = out.astype(np.int64)
    if out.min() < 0 or out.max() >= n:
        raise ValueError(f"{name} vertices must be in [0, {n}), got {out.min()}..{out.max()}")
    if np.unique(out).size != out.size:
        raise ValueError(f"a {name} visits each vertex once (a simple path, not a loop); "
                         f"{out.size - np.unique(out).size} vertices repeat")
    return out


def split_along_path(mesh: TriMesh, path: ArrayLike, *, name: str = "path") -> Repaired:
    """Split a surface along a path of its edges: every vertex strictly inside the path
    is doubled, the copy taking the faces on the path's right.

    The path's two ends stay single, so the cut is a slit: on a closed surface it opens
    a disk (`cut_seam`), inside a disk it makes a second boundary loop (the morph's
    mouth between the lips). Faces are oriented counter-clockwise; the path runs from
    ``path[0]`` to ``path[-1]``.

    Parameters
    ----------
    mesh : TriMesh
        A manifold surface.
    path : (k,) int array-like
        Distinct vertices, each joined to the next by an edge; k >= 3; ``path[1:-1]``
        are interior vertices (not on the boundary).
    name : str
        What the messages call the path ("seam" for `cut_seam`).

    Returns
    -------
    Repaired
        The input's vertices in order, then one copy of each of ``path[1:-1]``, in path
        order; ``kept_vertices`` gives the input vertex of every output vertex,
        ``kept_faces`` is every face, in order.

    Raises
    ------
    ValueError
        A path that is too short, repeats a vertex, leaves the mesh, steps between
        vertices that share no edge, or has an inner vertex on the boundary.

    Examples
    --------
    >>> import numpy as np
    >>> x, y = np.meshgrid(np.arange(3.0), np.arange(3.0))       # a 3 x 3 grid of squares
    >>> V = np.column_stack([x.ravel(), y.ravel(), np.zeros(9)])
    >>> F = [[a, a + 1, a + 4] for a in (0, 1, 3, 4)] + [[a, a + 4, a + 3] for a in (0, 1, 3, 4)]
    >>> r = split_along_path(TriMesh(V, F), [3, 4, 5])   # across the middle: 4 is doubled
    >>> r.kept_vertices.tolist()
    [0, 1, 2, 3, 4, 5, 6, 7, 8, 4]
    >>> below = r.mesh.faces[(r.mesh.faces == 9).any(axis=1)]    # the path's right: y < 1
    >>> np.setdiff1d(below, [9]).tolist()
    [0, 1, 3, 5]
    """
    return _split(mesh, _vertex_path(path, mesh.n_vertices, name), name)


def _split(mesh: TriMesh, path: IndexArray, name: str) -> Repaired:
    """`split_along_path` of a checked `_vertex_path`."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components as graph_components

    n = mesh.n_vertices
    a, b = path[:-1], path[1:]
    E = mesh.edges
    codes = E[:, 0] * n + E[:, 1]                     # sorted: the edges come from a sort
    want = np.minimum(a, b) * n + np.maximum(a, b)
    at = np.minimum(np.searchsorted(codes, want), len(codes) - 1)
    missing = codes[at] != want
    if missing.any():
        k = int(np.flatnonzero(missing)[0])
        raise ValueError(f"a {name} steps along edges of the mesh; vertices {a[k]} and {b[k]} "
                         f"({name} positions {k}, {k + 1}) share no edge")
    inner = path[1:-1]
    on_boundary = np.zeros(n, dtype=bool)
    on_boundary[mesh.boundary_halfedges.ravel()] = True
    if on_boundary[inner].any():
        k = int(inner[on_boundary[inner]][0])
        raise ValueError(f"only the ends of a {name} may lie on the boundary; vertex {k} inside "
                         "it is a boundary vertex")
    on_path = np.zeros(len(E), dtype=bool)
    on_path[at] = True
    # twins: the two halfedges of an interior edge sit side by side in halfedge_order
    H = mesh.halfedges
    counts = mesh.edge_face_counts
    first = np.cumsum(counts) - counts
    two = np.flatnonzero(counts == 2)
    order = mesh.halfedge_order
    twin = np.full(len(H), -1, dtype=np.int64)
    h1, h2 = order[first[two]], order[first[two] + 1]
    twin[h1], twin[h2] = h2, h1
    # the corners ("wedges") at the path's inner vertices, joined across every edge at
    # that vertex that is not on the path: two fans per vertex, one each side of the path
    is_inner = np.zeros(n, dtype=bool)
    is_inner[inner] = True
    h = np.flatnonzero(is_inner[H[:, 0]])             # halfedge v -> w, its corner at v
    keep = ~on_path[mesh.halfedge_edges[h]]
    t = twin[h[keep]]
    across = 3 * (t // 3) + (t % 3 + 1) % 3           # the twin's face, its corner at v
    node = np.full(len(H), -1, dtype=np.int64)
    node[h] = np.arange(h.size)
    adj = coo_matrix((np.ones(int(keep.sum())), (node[h[keep]], node[across])),
                     shape=(h.size, h.size))
    _, label = graph_components(adj, directed=False)
    # the right side of step v_i -> v_(i+1): the face of the halfedge v_(i+1) -> v_i, whose
    # corner at v_i ends it; that corner's fan gets the copy of v_i (i = 1 .. k-2)
    e1 = order[first[at[1:]]]
    e2 = order[np.minimum(first[at[1:]] + 1, len(order) - 1)]
    back = np.where(H[e1, 0] == b[1:], e1, e2)
    right_label = np.full(n, -1, dtype=np.int64)
    right_label[inner] = label[node[3 * (back // 3) + (back % 3 + 1) % 3]]
    corner_vertex = H[h, 0]
    gets_copy = label == right_label[corner_vertex]
    copy_of = np.full(n, -1, dtype=np.int64)
    copy_of[inner] = n + np.arange(inner.size)
    F = mesh.faces.copy().ravel()
    F[h[gets_copy]] = copy_of[corner_vertex[gets_copy]]
    V = np.vstack([mesh.vertices, mesh.vertices[inner]])
    return Repaired(TriMesh(V, F.reshape(-1, 3)),
                    np.concatenate([np.arange(n), inner]).astype(np.int64),
                    np.arange(mesh.n_faces, dtype=np.int64))
