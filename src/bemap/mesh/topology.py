"""Vectorised topology queries on a :class:`~bemap.mesh.core.TriMesh`."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components as _cc

from bemap._typing import IndexArray
from bemap.errors import NonManifoldError
from bemap.mesh.core import TriMesh

__all__ = [
    "boundary_loops",
    "connected_components",
    "edge_graph",
    "face_adjacency",
    "submesh",
    "uniform_laplacian",
    "vertex_adjacency",
    "vertex_fan_counts",
]


def vertex_adjacency(mesh: TriMesh) -> sp.csr_array:
    """(n, n) symmetric 0/1 adjacency matrix of the mesh edges.

    Examples
    --------
    >>> m = TriMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    >>> int(vertex_adjacency(m).sum())
    6
    """
    E = mesh.edges
    n = mesh.n_vertices
    rows = np.concatenate([E[:, 0], E[:, 1]])
    cols = np.concatenate([E[:, 1], E[:, 0]])
    A = sp.coo_array((np.ones(rows.size, dtype=np.int8), (rows, cols)), shape=(n, n))
    return sp.csr_array(A)


def connected_components(mesh: TriMesh) -> tuple[int, IndexArray]:
    """Connected components of the faces (through shared vertices).

    Returns
    -------
    count : int
    face_labels : (m,) int array
        Component index of every face.

    Examples
    --------
    >>> m = TriMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 0, 0], [6, 0, 0], [5, 1, 0]],
    ...             [[0, 1, 2], [3, 4, 5]])
    >>> connected_components(m)[0]
    2
    """
    _, labels = _cc(vertex_adjacency(mesh), directed=False)
    face_labels = labels[mesh.faces[:, 0]]
    # relabel by first appearance among faces so labels do not depend on unreferenced vertices
    _, first = np.unique(face_labels, return_index=True)
    order = np.argsort(first)
    remap = np.empty(labels.max() + 1, dtype=np.int64)
    remap[np.unique(face_labels)[order]] = np.arange(order.size)
    return int(order.size), remap[face_labels].astype(np.int64)


def vertex_fan_counts(mesh: TriMesh) -> IndexArray:
    """(n,) number of face fans around each vertex (1 for a manifold vertex).

    A fan is a maximal set of faces at a vertex connected through edges at that
    vertex. Two fans touching at a single vertex make a pinched (hourglass)
    vertex. Edges with more than two faces join all their faces.
    """
    fast = _fan_counts_oriented(mesh)
    if fast is not None:
        return fast
    F = mesh.faces
    m = mesh.n_faces
    he_edge = mesh.halfedge_edges  # (3m,), halfedge 3f+c goes F[f,c] -> F[f,c+1]
    he_face = np.repeat(np.arange(m), 3)
    he_corner = np.tile(np.arange(3), m)
    # halfedges sorted by edge: link consecutive halfedges of the same edge
    order = mesh.halfedge_order
    same = he_edge[order[1:]] == he_edge[order[:-1]]
    a, b = order[:-1][same], order[1:][same]
    # corner nodes: 3f + c at vertex F[f, c]. halfedge h = (f, c) joins corners c and c+1 of f.
    fa, ca, fb, cb = he_face[a], he_corner[a], he_face[b], he_corner[b]
    va0, va1 = F[fa, ca], F[fa, (ca + 1) % 3]
    vb0 = F[fb, cb]
    # corner of face fb at vertex va0 is cb if same direction as vb0 == va0 else (cb+1)%3
    cb_for_va0 = np.where(vb0 == va0, cb, (cb + 1) % 3)
    cb_for_va1 = np.where(vb0 == va1, cb, (cb + 1) % 3)
    rows = np.concatenate([3 * fa + ca, 3 * fa + (ca + 1) % 3])
    cols = np.concatenate([3 * fb + cb_for_va0, 3 * fb + cb_for_va1])
    G = sp.coo_array((np.ones(rows.size, dtype=np.int8), (rows, cols)), shape=(3 * m, 3 * m))
    _, labels = _cc(sp.csr_array(G), directed=False)
    corner_vertex = F.ravel()
    # distinct (vertex, fan label) pairs; each fan lies at one vertex, so the label decides
    first_vertex = np.zeros(labels.max() + 1, dtype=np.int64)
    first_vertex[labels] = corner_vertex
    return np.bincount(first_vertex, minlength=mesh.n_vertices).astype(np.int64)


def _fan_counts_oriented(mesh: TriMesh) -> IndexArray | None:
    """Fan counts of an edge-manifold, consistently oriented mesh; None for any other.

    There, corner ``3f + c`` (at ``F[f, c]``, where halfedge ``3f + c`` starts) has
    one successor around its vertex: the corner at the same vertex in the face across
    that halfedge. The fans are the weakly connected components of this successor
    graph (cycles, or paths ending at boundary halfedges), built directly in CSR
    form with one entry per corner (2x faster than the general corner graph).
    """
    counts = mesh.edge_face_counts
    if counts.size and counts.max() > 2:
        return None
    order = mesh.halfedge_order
    he_edge = np.take(mesh.halfedge_edges, order)
    same = he_edge[1:] == he_edge[:-1]
    a, b = order[:-1][same], order[1:][same]
    start = mesh.faces.ravel()  # halfedge h = 3f + j starts at F[f, j]
    N = start.size
    # the corner after h's start in its face: h - j + (j + 1) % 3
    after = np.arange(N).reshape(-1, 3)[:, [1, 2, 0]].ravel()
    after_a, after_b = np.take(after, a), np.take(after, b)
    if not np.array_equal(np.take(start, a), np.take(start, after_b)):
        return None  # a shared edge traversed the same way
    nxt = np.arange(N, dtype=np.int32)  # boundary corners point to themselves
    # across halfedge a (u -> v) lies its twin b (v -> u); the corner at u in b's face
    # is the one after b's start
    nxt[a] = after_b
    nxt[b] = after_a
    G = sp.csr_array((np.ones(N, dtype=np.int8), nxt, np.arange(N + 1, dtype=np.int32)),
                     shape=(N, N))
    k, labels = _cc(G, directed=True, connection="weak")
    fan_vertex = np.zeros(k, dtype=np.int64)
    fan_vertex[labels] = mesh.faces.ravel()  # each fan lies at one vertex
    return np.bincount(fan_vertex, minlength=mesh.n_vertices).astype(np.int64)


def boundary_loops(mesh: TriMesh) -> list[IndexArray]:
    """The boundary loops, each oriented like the faces and starting at its smallest index.

    Loops are sorted longest first (ties by first vertex). Trusts an
    edge-manifold, consistently oriented mesh (see `require_manifold`).

    Returns
    -------
    loops : list of (b_i,) int arrays

    Raises
    ------
    NonManifoldError
        If a boundary vertex has more than two boundary edges (pinched boundary).

    Examples
    --------
    >>> m = TriMesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]])
    >>> [loop.tolist() for loop in boundary_loops(m)]
    [[0, 1, 2, 3]]
    """
    H = mesh.boundary_halfedges
    if len(H) == 0:
        return []
    n = mesh.n_vertices
    out_deg = np.bincount(H[:, 0], minlength=n)
    in_deg = np.bincount(H[:, 1], minlength=n)
    bad = np.flatnonzero((out_deg > 1) | (in_deg > 1))
    if bad.size:
        raise NonManifoldError(
            f"expected each boundary vertex on exactly two boundary edges, found {bad.size} "
            f"pinched boundary vertices (several boundary loops meet there), first: "
            f"{bad[:5].tolist()}; split the mesh at these vertices", vertices=bad)
    nxt = np.full(n, -1, dtype=np.int64)
    nxt[H[:, 0]] = H[:, 1]
    visited = np.zeros(n, dtype=bool)
    loops: list[IndexArray] = []
    for start in np.sort(H[:, 0]):  # loop over boundary loops; the walk is O(b)
        if visited[start]:
            continue
        loop = [int(start)]
        visited[start] = True
        v = nxt[start]
        while v != start:
            if v < 0 or visited[v]:
                raise NonManifoldError(
                    f"boundary does not close into loops near vertex {int(v)}; the mesh is "
                    "not edge-manifold or inconsistently oriented there", vertices=[v])
            visited[v] = True
            loop.append(int(v))
            v = nxt[v]
        loops.append(np.asarray(loop, dtype=np.int64))
    loops.sort(key=lambda lp: (-len(lp), int(lp[0])))
    return loops


def edge_graph(mesh: TriMesh) -> sp.csr_array:
    """(n, n) symmetric graph of the mesh edges weighted by their 3D length.

    For shortest edge paths (``scipy.sparse.csgraph.dijkstra``).

    Examples
    --------
    >>> m = TriMesh([[0, 0, 0], [3, 0, 0], [0, 4, 0]], [[0, 1, 2]])
    >>> edge_graph(m).toarray()[1].tolist()
    [3.0, 0.0, 5.0]
    """
    E = mesh.edges
    w = np.linalg.norm(mesh.vertices[E[:, 0]] - mesh.vertices[E[:, 1]], axis=1)
    n = mesh.n_vertices
    G = sp.coo_array((np.concatenate([w, w]), (np.concatenate([E[:, 0], E[:, 1]]),
                                               np.concatenate([E[:, 1], E[:, 0]]))), shape=(n, n))
    return sp.csr_array(G)


def face_adjacency(mesh: TriMesh, faces: IndexArray | None = None) -> sp.csr_array:
    """(m, m) 0/1 matrix of faces that share an edge, among `faces` (default: all).

    Row and column i stand for ``faces[i]``; the diagonal is zero.

    Examples
    --------
    >>> m = TriMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], [[0, 1, 2], [1, 3, 2]])
    >>> face_adjacency(m).toarray().tolist()
    [[0.0, 1.0], [1.0, 0.0]]
    """
    sel = np.arange(mesh.n_faces) if faces is None else np.asarray(faces, dtype=np.int64)
    he = mesh.halfedge_edges.reshape(-1, 3)[sel]
    m = sel.size
    rows = np.repeat(np.arange(m), 3)
    inc = sp.csr_array((np.ones(3 * m), (rows, he.ravel())), shape=(m, len(mesh.edges)))
    A = sp.coo_array(inc @ inc.T)
    off = A.row != A.col
    return sp.csr_array((np.ones(int(off.sum())), (A.row[off], A.col[off])), shape=(m, m))


def submesh(mesh: TriMesh, faces: IndexArray) -> tuple[TriMesh, IndexArray]:
    """The faces `faces` as a mesh of their own, vertices renumbered in increasing order.

    Returns
    -------
    sub : TriMesh
        Local vertex i is ``mesh`` vertex ``vertices[i]``.
    vertices : (k,) int array
        The used vertices, increasing.

    Examples
    --------
    >>> m = TriMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], [[0, 1, 2], [1, 3, 2]])
    >>> sub, verts = submesh(m, np.array([1]))
    >>> verts.tolist(), sub.faces.tolist()
    ([1, 2, 3], [[0, 2, 1]])
    """
    F = mesh.faces[np.asarray(faces, dtype=np.int64)]
    verts = np.unique(F)
    local = np.searchsorted(verts, F)
    return TriMesh(mesh.vertices[verts], local), verts


def uniform_laplacian(mesh: TriMesh) -> sp.csr_array:
    """(n, n) graph Laplacian of the mesh edges (every weight 1): degree minus adjacency.

    Positive semi-definite, like `bemap.operators.cotangent_laplacian`.

    Examples
    --------
    >>> m = TriMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    >>> uniform_laplacian(m).toarray()[0].tolist()
    [2.0, -1.0, -1.0]
    """
    A = vertex_adjacency(mesh).astype(np.float64)
    return sp.csr_array(sp.diags_array(np.asarray(A.sum(axis=1)).ravel()) - A)
