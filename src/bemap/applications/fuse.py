r"""Head-face alignment and fusion (Section 5.4).

A scanned face N is fused into a head model M in four steps:

1. **alignment**: the similarity (scale, rotation, translation) that best carries
   N's landmarks onto M's (Umeyama's least-squares solution), applied to N;
2. **deformation** (5.4): the head is bent towards the face's landmarks,

   .. math:: V^{(k+1)} = \arg\min_V \|L_D (V - V^{(k)})\|^2
             + \lambda^2 \sum_\ell \|v_{P(\ell)} - q_\ell\|^2,

   with L_D the head's cotangent Laplacian, factored once;
3. **registration** f: S -> N of the face region S of the head onto the scan,
   through balanced disk maps and the landmarks (Section 5.2);
4. **blend**: :math:`v \leftarrow w v + (1 - w) f(v)` on S with
   :math:`w = 1 - (d(v, \partial S) / \max d)^2` and d a geodesic distance on S
   (fast marching, potpourri3d).

The fused head keeps the head's vertices, faces and their order. The face region
S is the part of the head inside a closed curve around the landmarks (shortest
edge paths between the landmarks of their convex outline), grown by a geodesic
margin, or a vertex set the user gives. The head's own holes inside S (eyes,
mouth) are filled for the disk maps only.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph

from bemap._typing import FloatArray, IndexArray
from bemap.applications.register import Landmarks, Registration, register_landmarks
from bemap.errors import LandmarkError, SolverError, TopologyError
from bemap.io import landmark_vertices, read_json
from bemap.mesh.checks import require_disk, require_manifold
from bemap.mesh.core import TriMesh
from bemap.mesh.fill import FilledMesh, fill_holes, loop_lengths
from bemap.mesh.topology import boundary_loops
from bemap.operators.laplacian import cotangent_laplacian
from bemap.solvers.sparse import SPDPattern

__all__ = ["FaceRegion", "Fusion", "LandmarkDeformer", "Similarity", "blend_weights",
           "deform_to_landmarks", "face_direction", "face_margin", "face_region", "fuse",
           "fuse_frames", "geodesic_distance", "pair_landmarks", "read_landmark_list",
           "similarity_transform"]

#: the paper's lambda^2 of (5.4)
DEFAULT_LAMBDA2 = 0.03


@dataclass(frozen=True)
class Similarity:
    """x -> scale * R x + t.

    Attributes
    ----------
    scale : float
    rotation : (3, 3) float array
        A proper rotation (determinant +1).
    translation : (3,) float array
    """

    scale: float
    rotation: FloatArray
    translation: FloatArray

    def apply(self, points: FloatArray) -> FloatArray:
        """(k, 3) points carried by the transform."""
        return self.scale * np.asarray(points, dtype=np.float64) @ self.rotation.T \
            + self.translation


def similarity_transform(source: FloatArray, target: FloatArray, *,
                         scaling: bool = True) -> Similarity:
    """The similarity that best carries `source` points onto `target` (least squares).

    Parameters
    ----------
    source, target : (k, 3) float arrays
        Corresponding points, k >= 3, not all on one line.
    scaling : bool, optional
        Fit the scale too (default) or keep it at 1 (a rigid motion).

    Returns
    -------
    Similarity

    Raises
    ------
    LandmarkError
        Fewer than 3 pairs, different counts, non-finite points, or points on a line.

    References
    ----------
    S. Umeyama, Least-squares estimation of transformation parameters between two
    point patterns, IEEE TPAMI 13(4), 1991.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> X = rng.normal(size=(6, 3))
    >>> c, s = np.cos(0.3), np.sin(0.3)
    >>> R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    >>> T = similarity_transform(X, 2.0 * X @ R.T + [1, 2, 3])
    >>> round(T.scale, 12), bool(np.allclose(T.rotation, R))
    (2.0, True)
    """
    A = np.asarray(source, dtype=np.float64)
    B = np.asarray(target, dtype=np.float64)
    if A.ndim != 2 or A.shape[1] != 3 or A.shape != B.shape:
        raise LandmarkError(f"expected two (k, 3) point sets of one size, got {A.shape} and "
                            f"{B.shape}")
    if len(A) < 3:
        raise LandmarkError(f"expected at least 3 landmark pairs for an alignment, got {len(A)}")
    if not (np.isfinite(A).all() and np.isfinite(B).all()):
        raise LandmarkError("landmark positions contain NaN or infinity")
    ma, mb = A.mean(0), B.mean(0)
    A0, B0 = A - ma, B - mb
    sv = np.linalg.svd(A0, compute_uv=False)
    if sv[1] <= 1e-12 * max(sv[0], 1e-300):
        raise LandmarkError("the source landmarks lie on one line (or one point); an alignment "
                            "needs at least 3 points not on a line")
    U, S, Vt = np.linalg.svd(B0.T @ A0)
    D = np.ones(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        D[2] = -1.0
    R = (U * D) @ Vt
    s = float((S * D).sum() / (A0 ** 2).sum()) if scaling else 1.0
    return Similarity(s, R, mb - s * ma @ R.T)


@dataclass(frozen=True)
class Deformation:
    """The head after (5.4).

    Attributes
    ----------
    vertices : (n, 3) float array
    residuals : list of float
        Largest landmark distance to its target after each iteration (head units),
        the initial one first.
    iterations : int
    """

    vertices: FloatArray
    residuals: list[float]
    iterations: int


def deform_to_landmarks(mesh: TriMesh, landmarks: IndexArray, targets: FloatArray, *,
                        lam2: float = DEFAULT_LAMBDA2, iterations: int = 30,
                        tol: float = 1e-5, backend: str = "auto") -> Deformation:
    r"""Bend `mesh` so its landmark vertices approach `targets`: the iteration (5.4).

    Each step solves :math:`(L_D^\top L_D + \lambda^2 P^\top P) \Delta = \lambda^2
    P^\top (q - V^{(k)}_P)` with the one factorization of the original mesh's
    cotangent Laplacian; the displacement stays biharmonic-smooth and the landmark
    residual shrinks geometrically (faster for larger lambda).

    Parameters
    ----------
    mesh : TriMesh
        A manifold, connected surface.
    landmarks : (k,) int array
        Vertex indices P.
    targets : (k, 3) float array
        Their targets q.
    lam2 : float, optional
        lambda^2 (the paper: 0.03).
    iterations : int, optional
        At most this many steps.
    tol : float, optional
        Stop once every landmark is within `tol` times the bounding-box diagonal.
    backend : str, optional
        Sparse backend.

    Returns
    -------
    Deformation

    Raises
    ------
    LandmarkError
        Bad indices, repeated landmarks, non-finite targets.
    ValueError
        lam2 not positive.

    Examples
    --------
    >>> from bemap.shapes import bumpy_cap
    >>> m = bumpy_cap(8, rng=0)
    >>> d = deform_to_landmarks(m, np.array([0]), m.vertices[[0]] + [0, 0, 0.1], lam2=1.0)
    >>> bool(d.residuals[-1] < 1e-3 * d.residuals[0])
    True
    """
    return LandmarkDeformer(mesh, landmarks, lam2=lam2, backend=backend).deform(
        targets, iterations=iterations, tol=tol)


class LandmarkDeformer:
    """The iteration (5.4) for one mesh and landmark set: factored once, run for many targets.

    Parameters
    ----------
    mesh : TriMesh
        A manifold, connected surface.
    landmarks : (k,) int array
        Vertex indices P.
    lam2 : float, optional
        lambda^2.
    fixed : (j,) int array, optional
        Vertices that do not move (a Dirichlet condition); default none.
    backend : str, optional
        Sparse backend.

    Raises
    ------
    LandmarkError
        Bad or repeated indices.
    ValueError
        lam2 not positive.
    SolverError
        A singular system (a head of several components).
    """

    def __init__(self, mesh: TriMesh, landmarks: IndexArray, *, lam2: float = DEFAULT_LAMBDA2,
                 fixed: IndexArray | None = None, backend: str = "auto") -> None:
        if not lam2 > 0:
            raise ValueError(f"lam2 must be positive, got {lam2}")
        self.mesh = mesh
        self.P = _check_indices(landmarks, mesh.vertices, "landmarks", min_count=1)
        self.lam2 = float(lam2)
        n, P = mesh.n_vertices, self.P
        free = np.ones(n, dtype=bool)
        if fixed is not None:
            free[np.asarray(fixed, dtype=np.int64)] = False
            if not free[P].all():
                raise LandmarkError("a landmark is also a fixed vertex; the deformation cannot "
                                    "move it")
        self.free = np.flatnonzero(free)
        pos = np.full(n, -1, dtype=np.int64)
        pos[self.free] = np.arange(self.free.size)
        self.Pf = pos[P]
        L = cotangent_laplacian(mesh)
        A = sp.csr_array(L.T @ L + sp.coo_array((np.full(P.size, lam2), (P, P)), shape=(n, n)))
        A = sp.coo_array(A[self.free][:, self.free])
        A.sum_duplicates()
        up = A.row <= A.col
        self.pattern = SPDPattern(self.free.size, A.row[up].astype(np.int64),
                                  A.col[up].astype(np.int64), backend=backend)
        try:
            self.pattern.factor(A.data[up])
        except SolverError as exc:
            raise SolverError(f"the deformation system of (5.4) is singular ({exc}); is the "
                              "mesh connected?") from None
        V = mesh.vertices
        self.diag = float(np.linalg.norm(V.max(0) - V.min(0)))

    def deform(self, targets: FloatArray, *, iterations: int = 30, tol: float = 1e-5
               ) -> Deformation:
        """Run (5.4) from the mesh's own vertices towards `targets` ((k, 3))."""
        P = self.P
        q = np.asarray(targets, dtype=np.float64)
        if q.shape != (P.size, 3) or not np.isfinite(q).all():
            raise LandmarkError(f"expected ({P.size}, 3) finite landmark targets, got shape "
                                f"{q.shape}")
        m = self.free.size
        V = self.mesh.vertices.copy()
        residuals = [float(np.linalg.norm(V[P] - q, axis=1).max())]
        k = 0
        for k in range(1, iterations + 1):  # noqa: B007 - optimiser iterations
            r = q - V[P]
            for c in range(3):
                rhs = np.zeros(m)
                np.add.at(rhs, self.Pf, self.lam2 * r[:, c])
                V[self.free, c] += self.pattern.solve(rhs)
            residuals.append(float(np.linalg.norm(V[P] - q, axis=1).max()))
            if residuals[-1] <= tol * self.diag:
                break
        return Deformation(V, residuals, k)


def _check_indices(idx: Any, vertices: FloatArray, what: str, *, min_count: int = 3
                   ) -> IndexArray:
    """Validated, distinct vertex indices (by default at least three: a similarity
    needs them)."""
    if isinstance(idx, np.ndarray):
        idx = idx.tolist()
    return landmark_vertices(idx, vertices, what, unique=True, min_count=min_count)


def read_landmark_list(path: str | os.PathLike[str], mesh: TriMesh, *,
                       name: str | None = None) -> IndexArray:
    """An ordered list of landmark vertices from JSON.

    Accepted: a list of indices; ``{"key": [...]}`` (the first list of integers,
    or ``key`` given as ``FILE#key``); per-mesh sets ``{"<stem>": {"key": [...]}}``
    picked by `name`, the mesh file's stem (a key named like ``landmarks*`` first).

    Raises
    ------
    MeshIOError
        Unreadable or not JSON.
    LandmarkError
        No landmark list for this mesh, or indices out of range or repeated.
    """
    spath, _, key = str(path).partition("#")
    data = read_json(spath, "landmark file")

    def is_list(v: Any) -> bool:
        return isinstance(v, list) and len(v) > 0 and all(
            isinstance(x, int) and not isinstance(x, bool) for x in v)

    def pick(d: dict[str, Any]) -> Any:
        if key:
            if key not in d:
                raise LandmarkError(f"the landmark file {spath} has no key {key!r}; keys: "
                                    f"{sorted(d)[:10]}")
            return d[key]
        named = [k for k in d if k.startswith("landmarks") and is_list(d[k])]
        lists = named or [k for k in d if is_list(d[k])]
        return d[lists[0]] if lists else None

    found: Any = None
    if is_list(data):
        found = data
    elif isinstance(data, dict):
        if name is not None and isinstance(data.get(name), dict):
            found = pick(data[name])
        else:
            found = pick(data)
    if found is None:
        raise LandmarkError(f"found no list of landmark vertex indices in {spath}"
                            + (f" for {name!r}" if name else "") + "; expected a list of "
                            "integers, {\"key\": [...]}, or per-mesh sets keyed by file stem")
    return _check_indices(found, mesh.vertices, f"landmarks from {Path(spath).name}",
                          min_count=1)


def pair_landmarks(head: IndexArray, face: IndexArray) -> tuple[IndexArray, IndexArray, str]:
    """Pair two ordered landmark lists; 68 (ibug / Multi-PIE) with 51 drops the 17 jaw points.

    Raises
    ------
    LandmarkError
        If the counts differ otherwise.
    """
    if head.size == face.size:
        return head, face, "paired in order"
    if {head.size, face.size} == {68, 51}:
        note = "68-point layout paired with 51 by dropping the 17 jaw points"
        return (head[17:], face, note) if head.size == 68 else (head, face[17:], note)
    raise LandmarkError(f"the head has {head.size} landmarks and the face {face.size}; give the "
                        "same number in the same order (or the 68-point ibug layout against its "
                        "51 inner points)")


def geodesic_distance(mesh: TriMesh, sources: IndexArray) -> FloatArray:
    """(n,) geodesic distance to the nearest of the `sources` vertices.

    Fast marching on the triangles (potpourri3d, geometry-central): exactly 0 at
    every source, first-order accurate elsewhere. The heat method was tried first:
    with thousands of source vertices it left them at up to 1.5 cm from themselves
    on the ICT head.

    Raises
    ------
    ImportError
        Without potpourri3d.

    Examples
    --------
    >>> from bemap.shapes import planar_disk
    >>> m = planar_disk(12)
    >>> d = geodesic_distance(m, np.array([0]))       # vertex 0 is the centre
    >>> bool(abs(d - np.linalg.norm(m.vertices, axis=1)).max() < 0.05)
    True
    """
    import potpourri3d as pp3d

    solver = pp3d.MeshFastMarchingDistanceSolver(mesh.vertices, mesh.faces)
    # potpourri3d takes each source as a one-point curve of (vertex, no barycentrics)
    curves: list[list[tuple[int, list[float]]]] = [
        [(int(v), [])] for v in np.asarray(sources).ravel()]
    d = np.asarray(solver.compute_distance(curves, [], False)).ravel()
    return np.maximum(d, 0.0)


def _edge_graph(mesh: TriMesh) -> sp.csr_array:
    E = mesh.edges
    w = np.linalg.norm(mesh.vertices[E[:, 0]] - mesh.vertices[E[:, 1]], axis=1)
    n = mesh.n_vertices
    G = sp.coo_array((np.concatenate([w, w]), (np.concatenate([E[:, 0], E[:, 1]]),
                                               np.concatenate([E[:, 1], E[:, 0]]))), shape=(n, n))
    return sp.csr_array(G)


def _outline(mesh: TriMesh, landmarks: IndexArray) -> IndexArray:
    """Indices into `landmarks` of their convex outline, in order around it."""
    from scipy.spatial import ConvexHull

    X = mesh.vertices[landmarks]
    X0 = X - X.mean(0)
    _, _, Vt = np.linalg.svd(X0, full_matrices=False)
    try:
        hull = ConvexHull(X0 @ Vt[:2].T)
    except Exception as exc:  # qhull: flat or too few points
        raise LandmarkError(f"the face landmarks have no convex outline ({exc}); give at least "
                            "3 landmarks around the face") from None
    return np.asarray(hull.vertices, dtype=np.int64)


def _closed_curve(mesh: TriMesh, corners: IndexArray) -> IndexArray:
    """Vertices of the shortest edge paths joining `corners` cyclically."""
    G = _edge_graph(mesh)
    _, pred = csgraph.dijkstra(G, indices=corners, return_predecessors=True)
    pieces = []
    for i in range(len(corners)):  # over the outline's corners
        b = corners[(i + 1) % len(corners)]
        path = [b]
        while path[-1] != corners[i]:
            p = pred[i, path[-1]]
            if p < 0:
                raise TopologyError("two face landmarks lie on different components of the head; "
                                    "the head must be one connected surface")
            path.append(p)
        pieces.append(np.array(path))
    return np.unique(np.concatenate(pieces))


def _submesh(mesh: TriMesh, faces: IndexArray) -> tuple[TriMesh, IndexArray]:
    """The faces `faces` with their vertices renumbered in increasing head order."""
    F = mesh.faces[faces]
    verts = np.unique(F)
    local = np.searchsorted(verts, F)
    return TriMesh(mesh.vertices[verts], local), verts


@dataclass(frozen=True)
class FaceRegion:
    """The face region S of a head.

    Attributes
    ----------
    vertices : (k,) int array
        Head indices of S's vertices, increasing (local index i is head vertex vertices[i]).
    faces : (m,) int array
        Head indices of S's faces.
    mesh : TriMesh
        S on its own (local indices).
    filled : FilledMesh
        S with the head's own holes inside it filled: a disk (the first k vertices are S's).
    seam : (b,) int array
        Local indices of S's outer boundary loop, the seam with the rest of the head.
    margin : float or None
        The geodesic margin used (None for a given vertex set).
    """

    vertices: IndexArray
    faces: IndexArray
    mesh: TriMesh
    filled: FilledMesh
    seam: IndexArray
    margin: float | None = None


def _region_from_faces(head: TriMesh, faces: IndexArray, margin: float | None) -> FaceRegion:
    if faces.size == 0:
        raise TopologyError("the face region is empty; give a larger margin or a larger vertex set")
    S, verts = _submesh(head, faces)
    loops = boundary_loops(S)
    if not loops:
        raise TopologyError("the face region is the whole (closed) head; give a smaller margin")
    head_bnd = np.zeros(head.n_vertices, dtype=bool)
    for lp in boundary_loops(head):  # over the head's boundary loops
        head_bnd[lp] = True
    cut = [lp for lp in loops if not head_bnd[verts[lp]].all()]
    if not cut and len(loops) == 1:   # the region is the whole of an open surface
        cut = loops
    if len(cut) != 1:
        raise TopologyError(f"the face region has {len(cut)} boundary loops of its own (expected "
                            "1, plus the head's holes inside it); it is not a disk: give another "
                            "margin or region")
    holes = [lp for lp in loops if head_bnd[verts[lp]].all()]
    seam_len = loop_lengths(S.vertices, cut)[0]
    if holes and loop_lengths(S.vertices, holes).max() > seam_len:
        raise TopologyError("the face region holds a boundary loop of the head longer than its "
                            "own seam (a face region holds only small holes: eyes, mouth); give "
                            "a smaller margin or another region")
    filled = fill_holes(S, outer_vertex=int(cut[0][0])) if len(loops) > 1 else \
        FilledMesh.unfilled(S, cut[0])
    try:
        require_disk(filled.mesh)
    except TopologyError as exc:
        raise TopologyError(f"the face region is not a disk ({exc}); give another margin or "
                            "region") from None
    return FaceRegion(verts, faces, S, filled, cut[0], margin)


def _inside(mesh: TriMesh, P: IndexArray) -> np.ndarray:
    """(n,) mask of the vertices on or inside the closed curve around the landmarks' outline."""
    hull = _outline(mesh, P)
    curve = _closed_curve(mesh, P[hull])
    inner = np.setdiff1d(P, curve)
    if inner.size == 0:
        raise LandmarkError("every face landmark lies on the outline; give landmarks inside the "
                            "face too (eyes, nose, mouth)")
    seed = inner[np.argmin(np.linalg.norm(mesh.vertices[inner] - mesh.vertices[P].mean(0),
                                          axis=1))]
    on = np.zeros(mesh.n_vertices, dtype=bool)
    on[curve] = True
    E = mesh.edges[~(on[mesh.edges[:, 0]] | on[mesh.edges[:, 1]])]
    A = sp.coo_array((np.ones(len(E)), (E[:, 0], E[:, 1])), shape=(mesh.n_vertices,) * 2)
    _, comp = csgraph.connected_components(A, directed=False)
    inside = (comp == comp[seed]) & ~on
    if not (~on & ~inside).any():
        raise TopologyError("the outline around the face landmarks does not separate the face "
                            "from the rest of the surface; check the landmarks")
    return inside | on


def face_margin(face: TriMesh, landmarks: IndexArray, *, quantile: float = 0.5) -> float:
    """A margin that makes the head's face region about as large as the scanned face.

    The geodesic distance on the face from the inside of its landmark outline to
    its boundary, at the `quantile` of the boundary vertices (the median), times 0.9.
    On the ICT head with the chy scans the median reaches the chin and the forehead;
    the 10th percentile, tried first, stopped at the lower lip (same seam quality).
    """
    inside = _inside(face, _check_indices(landmarks, face.vertices, "face landmarks"))
    d = geodesic_distance(face, np.flatnonzero(inside))
    b = np.flatnonzero(face.boundary_mask)
    return 0.9 * float(np.quantile(d[b], quantile))


def face_region(head: TriMesh, landmarks: IndexArray, *, margin: float | None = None,
                vertices: IndexArray | None = None) -> FaceRegion:
    """The face region S: inside the landmarks' outline, grown by a geodesic margin.

    Parameters
    ----------
    head : TriMesh
        A manifold, connected head.
    landmarks : (k,) int array
        Face landmark vertices (k >= 3).
    margin : float, optional
        Geodesic margin in head units (default: 15 % of the landmarks' extent).
    vertices : (j,) int array, optional
        The region's vertices, given instead: S is the faces with all three
        corners among them.

    Returns
    -------
    FaceRegion

    Raises
    ------
    TopologyError
        If the region is not a disk (with the head's own holes filled).
    LandmarkError
        Bad landmarks.

    Examples
    --------
    >>> from bemap.applications.broadcast.faces import head_surface
    >>> h = head_surface(points=1500)
    >>> r = face_region(h.mesh, h.landmarks)
    >>> r.filled.mesh.euler_characteristic
    1
    """
    require_manifold(head)
    if vertices is not None:
        keep = np.zeros(head.n_vertices, dtype=bool)
        keep[_check_indices(vertices, head.vertices, "region vertices", min_count=1)] = True
        return _region_from_faces(head, np.flatnonzero(keep[head.faces].all(axis=1)), None)
    P = _check_indices(landmarks, head.vertices, "face landmarks")
    inside = _inside(head, P)
    if margin is None:
        ext = np.linalg.norm(head.vertices[P].max(0) - head.vertices[P].min(0))
        margin = 0.15 * float(ext)
    if margin < 0 or not np.isfinite(margin):
        raise ValueError(f"margin must be a non-negative number, got {margin}")
    d = geodesic_distance(head, np.flatnonzero(inside))
    keep = (d <= margin) | inside
    faces = np.flatnonzero(keep[head.faces].all(axis=1))
    faces = _absorb_islands(head, faces)
    return _region_from_faces(head, faces, float(margin))


def _face_adjacency(mesh: TriMesh, faces: IndexArray) -> sp.csr_array:
    """Faces adjacent through an edge, restricted to `faces` (local indices)."""
    he = mesh.halfedge_edges.reshape(-1, 3)[faces]
    m = faces.size
    rows = np.repeat(np.arange(m), 3)
    inc = sp.csr_array((np.ones(3 * m), (rows, he.ravel())), shape=(m, len(mesh.edges)))
    return sp.csr_array(inc @ inc.T)


def _absorb_islands(head: TriMesh, faces: IndexArray) -> IndexArray:
    """`faces` plus every component of the rest but the largest (the rest of the head)."""
    chosen = np.zeros(head.n_faces, dtype=bool)
    chosen[faces] = True
    # keep S's own component holding most faces, then fill its islands
    if faces.size:
        _, cs = csgraph.connected_components(_face_adjacency(head, faces), directed=False)
        main = np.bincount(cs).argmax()
        chosen[:] = False
        chosen[faces[cs == main]] = True
    rest = np.flatnonzero(~chosen)
    if rest.size:
        _, cr = csgraph.connected_components(_face_adjacency(head, rest), directed=False)
        biggest = np.bincount(cr).argmax()
        chosen[rest[cr != biggest]] = True
    return np.flatnonzero(chosen)


def blend_weights(region: FaceRegion) -> FloatArray:
    r"""(k,) weights :math:`w = 1 - (d / \max d)^2` on S: 1 on the seam, 0 at the farthest point.

    d is the geodesic distance (fast marching) to the seam on S with its holes filled.

    Examples
    --------
    >>> from bemap.applications.broadcast.faces import head_surface
    >>> h = head_surface(points=1500)
    >>> w = blend_weights(face_region(h.mesh, h.landmarks))
    >>> float(w.min()), float(w.max())
    (0.0, 1.0)
    """
    d = geodesic_distance(region.filled.mesh, region.seam)[: region.mesh.n_vertices]
    d[region.seam] = 0.0
    top = float(d.max())
    if not top > 0:
        raise TopologyError("the face region has no interior; give a larger margin")
    return 1.0 - (d / top) ** 2


@dataclass(frozen=True)
class Fusion:
    """A face fused into a head.

    Attributes
    ----------
    mesh : TriMesh
        The fused head: the head's faces and vertex order.
    deformed : (n, 3) float array
        The head after alignment (5.4), before the blend.
    region : FaceRegion
    weights : (k,) float array
        w on S's vertices.
    transform : Similarity
        Carries the face's coordinates into the head's.
    face : TriMesh
        The face after that transform.
    registration : Registration
        f: S (filled) -> the aligned face.
    head_landmarks, face_landmarks : (k,) int arrays
        The pairs used.
    report : dict
        Seam gap, normal jump, landmark residuals and folds (see `fuse`).
    lam2, iterations, backend : float, int, str
        The settings of (5.4), reused by `fuse_frames`.
    """

    mesh: TriMesh
    deformed: FloatArray
    region: FaceRegion
    weights: FloatArray
    transform: Similarity
    face: TriMesh
    registration: Registration
    head_landmarks: IndexArray
    face_landmarks: IndexArray
    report: dict[str, Any] = field(default_factory=dict)
    lam2: float = DEFAULT_LAMBDA2
    iterations: int = 30
    backend: str = "auto"


def _normals(V: FloatArray, F: IndexArray) -> FloatArray:
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)


def seam_report(head: TriMesh, before: FloatArray, after: FloatArray, region: FaceRegion
                ) -> dict[str, float]:
    """Where the fused face meets the head: gaps and normal jumps.

    ``seam_gap``: the largest distance a seam vertex moved (the blend keeps it).
    ``seam_ring_step``: the largest move of the first ring of S's vertices inside the
    seam, the step the face makes where it leaves the head. ``normal_jump_deg``: the
    largest angle between the normals of the two faces across a seam edge, after the
    blend (``normal_jump_before_deg`` on the head alone). Lengths are fractions of the
    head's bounding-box diagonal.
    """
    diag = float(np.linalg.norm(before.max(0) - before.min(0)))
    seam = region.vertices[region.seam]
    gap = float(np.linalg.norm(after[seam] - before[seam], axis=1).max())
    on = np.zeros(head.n_vertices, dtype=bool)
    on[seam] = True
    inS = np.zeros(head.n_vertices, dtype=bool)
    inS[region.vertices] = True
    E = head.edges
    touch = on[E[:, 0]] ^ on[E[:, 1]]
    ring = np.unique(np.where(on[E[touch, 0]], E[touch, 1], E[touch, 0]))
    ring = ring[inS[ring]]
    step = float(np.linalg.norm(after[ring] - before[ring], axis=1).max()) if ring.size else 0.0
    # seam edges: both ends on the seam, one face in S and one outside
    face_in = np.zeros(head.n_faces, dtype=bool)
    face_in[region.faces] = True
    he_edge = head.halfedge_edges
    he_face = np.repeat(np.arange(head.n_faces), 3)
    seam_edge = on[E[:, 0]] & on[E[:, 1]]
    sel = seam_edge[he_edge]
    inner = np.full(len(E), -1)
    outer = np.full(len(E), -1)
    inner[he_edge[sel & face_in[he_face]]] = he_face[sel & face_in[he_face]]
    outer[he_edge[sel & ~face_in[he_face]]] = he_face[sel & ~face_in[he_face]]
    both = (inner >= 0) & (outer >= 0)

    def jump(V: FloatArray) -> float:
        if not both.any():
            return 0.0
        N = _normals(V, head.faces)
        c = np.clip((N[inner[both]] * N[outer[both]]).sum(1), -1.0, 1.0)
        return float(np.degrees(np.arccos(c)).max())

    return {"seam_gap": gap / diag, "seam_ring_step": step / diag,
            "normal_jump_deg": jump(after), "normal_jump_before_deg": jump(before),
            "seam_vertices": int(seam.size), "head_diagonal": diag}


def fuse(head: TriMesh, face: TriMesh, head_landmarks: IndexArray, face_landmarks: IndexArray,
         *, lam2: float = DEFAULT_LAMBDA2, iterations: int = 30, margin: float | None = None,
         region_vertices: IndexArray | None = None, backend: str = "auto",
         progress: Callable[[str], None] | None = None) -> Fusion:
    """Fuse a scanned face into a head model (Section 5.4).

    Parameters
    ----------
    head : TriMesh
        A manifold, connected head (holes allowed: neck, eyes, mouth).
    face : TriMesh
        A disk: the scanned face.
    head_landmarks, face_landmarks : (k,) int arrays
        Corresponding landmark vertices, in the same order.
    lam2 : float, optional
        lambda^2 of (5.4) (the paper: 0.03).
    iterations : int, optional
        At most this many steps of (5.4).
    margin : float, optional
        The face region's geodesic margin in head units (see `face_region`).
    region_vertices : (j,) int array, optional
        The face region's head vertices, instead of the landmark outline.
    backend : str, optional
        Sparse backend.
    progress : callable, optional
        Called with one line per stage.

    Returns
    -------
    Fusion
        With ``report``: ``seam_gap``, ``seam_ring_step``, ``normal_jump_deg``,
        ``normal_jump_before_deg`` (see `seam_report`), ``alignment_rms`` (landmarks
        after the similarity), ``deformation_residual_max``, ``landmark_residual_max``
        and ``_mean`` (fused head landmarks to the face's, fractions of the head
        diagonal), ``registration_folds`` (in the disk), ``flipped_faces`` (faces of
        S whose normal turned more than 90 degrees), ``region_vertices``, ``margin``.

    Raises
    ------
    MeshError
        A head that is not manifold, a face that is not a disk.
    LandmarkError
        Bad landmarks.
    TopologyError
        A face region that is not a disk.

    Examples
    --------
    >>> from bemap.applications.broadcast.faces import face_surface, head_surface
    >>> h, f = head_surface(points=1500), face_surface(rings=10)
    >>> fu = fuse(h.mesh, f.mesh, h.landmarks, f.landmarks)
    >>> fu.mesh.n_vertices == h.mesh.n_vertices, fu.report["seam_gap"]
    (True, 0.0)
    """
    say = progress or (lambda s: None)
    require_manifold(head)
    require_disk(face)
    P = _check_indices(head_landmarks, head.vertices, "head landmarks")
    Q = _check_indices(face_landmarks, face.vertices, "face landmarks")
    if P.size != Q.size:
        raise LandmarkError(f"expected as many head landmarks as face landmarks, got {P.size} "
                            f"and {Q.size}")
    T = similarity_transform(face.vertices[Q], head.vertices[P])
    aligned = TriMesh(T.apply(face.vertices), face.faces)
    diag = float(np.linalg.norm(head.vertices.max(0) - head.vertices.min(0)))
    q = aligned.vertices[Q]
    rms = float(np.sqrt(((q - head.vertices[P]) ** 2).sum(1).mean()))
    say(f"aligned: scale {T.scale:.4g}, landmark RMS {100 * rms / diag:.2f} % of the head diagonal")
    deformer = LandmarkDeformer(head, P, lam2=lam2, backend=backend)
    deformation = deformer.deform(q, iterations=iterations)
    deformed = TriMesh(deformation.vertices, head.faces)
    say(f"deformed (5.4) in {deformation.iterations} steps: landmark residual "
        f"{100 * deformation.residuals[-1] / diag:.3f} %")
    if margin is None and region_vertices is None:
        margin = face_margin(aligned, Q)
    region = face_region(deformed, P, margin=margin, vertices=region_vertices)
    pos = np.full(head.n_vertices, -1, dtype=np.int64)
    pos[region.vertices] = np.arange(region.vertices.size)
    if (pos[P] < 0).any():
        raise LandmarkError("some head landmarks lie outside the face region; give a region that "
                            "contains them")
    w = blend_weights(region)
    say(f"face region: {region.vertices.size} vertices, {region.seam.size} on the seam")
    reg = register_landmarks(region.filled.mesh, aligned, Landmarks(pos[P], Q), backend=backend)
    say(f"registered onto the face: {reg.info['folds']} folds")
    k = region.mesh.n_vertices
    fv = reg.mesh.vertices[:k]
    V = deformation.vertices.copy()
    S = region.vertices
    V[S] = w[:, None] * V[S] + (1.0 - w[:, None]) * fv
    fused = TriMesh(V, head.faces)
    report = _report(head, deformation, fused, region, P, q, rms, diag, reg)
    return Fusion(fused, deformation.vertices, region, w, T, aligned, reg, P, Q, report,
                  lam2, iterations, backend)


def _report(head: TriMesh, deformation: Deformation, fused: TriMesh, region: FaceRegion,
            P: IndexArray, q: FloatArray, rms: float, diag: float,
            reg: Registration) -> dict[str, Any]:
    V0 = deformation.vertices
    Fs = head.faces[region.faces]
    flip = int(((_normals(fused.vertices, Fs) * _normals(V0, Fs)).sum(1) < 0).sum())
    res = np.linalg.norm(fused.vertices[P] - q, axis=1) / diag
    return {
        **seam_report(head, V0, fused.vertices, region),
        "alignment_rms": rms / diag,
        "deformation_iterations": deformation.iterations,
        "deformation_residual_max": deformation.residuals[-1] / diag,
        "landmark_residual_max": float(res.max()), "landmark_residual_mean": float(res.mean()),
        "registration_folds": int(reg.info["folds"]), "flipped_faces": flip,
        "region_vertices": int(region.vertices.size), "region_faces": int(region.faces.size),
        "margin": region.margin,
    }


def face_direction(head: TriMesh, region: FaceRegion) -> FloatArray:
    """(3,) unit vector: the area-weighted mean normal of S, the way the face looks."""
    V, Fs = head.vertices, head.faces[region.faces]
    n = np.cross(V[Fs[:, 1]] - V[Fs[:, 0]], V[Fs[:, 2]] - V[Fs[:, 0]]).sum(0)
    return n / max(float(np.linalg.norm(n)), 1e-300)


def fuse_frames(fusion: Fusion, frames: FloatArray, *, redeform: bool = True) -> FloatArray:
    """(t, n, 3) heads: each frame of the face fused into the head as `fusion` was.

    Every frame must have the fused face's connectivity (a morph or broadcast
    sequence on one mesh). The alignment, face region, weights and registration
    are reused. With `redeform`, S is also bent (5.4) by each frame's landmark
    motion relative to the fused face, with its seam held fixed (one factorization
    for all frames): a jaw that opens moves the head's chin inside S, the mouth's
    motion is not damped by the weights, and nothing outside S moves.

    Raises
    ------
    ValueError
        Frames of another vertex count.
    """
    Fr = np.asarray(frames, dtype=np.float64)
    if Fr.ndim != 3 or Fr.shape[1:] != (fusion.face.n_vertices, 3):
        raise ValueError(f"expected frames of shape (t, {fusion.face.n_vertices}, 3), got "
                         f"{Fr.shape}")
    region = fusion.region
    k = region.mesh.n_vertices
    tri = fusion.registration.target_faces[:k]
    bary = fusion.registration.barycentric[:k]
    corners = fusion.face.faces[tri]                                 # (k, 3)
    S = region.vertices
    w = fusion.weights[:, None]
    pos = np.full(fusion.mesh.n_vertices, -1, dtype=np.int64)
    pos[S] = np.arange(k)
    PS = pos[fusion.head_landmarks]
    deformer = None
    if redeform:
        filled = region.filled.mesh
        base = filled.vertices.copy()
        base[:k] = fusion.deformed[S]
        deformer = LandmarkDeformer(TriMesh(base, filled.faces), PS, lam2=fusion.lam2,
                                    fixed=region.seam, backend=fusion.backend)
    q0 = fusion.face.vertices[fusion.face_landmarks]
    out = np.broadcast_to(fusion.deformed, (len(Fr), *fusion.deformed.shape)).copy()
    T = fusion.transform
    for i in range(len(Fr)):  # over frames
        X = T.apply(Fr[i])
        VS = fusion.deformed[S]
        if deformer is not None:
            moved = X[fusion.face_landmarks] - q0
            if np.abs(moved).max() > 0:
                VS = deformer.deform(fusion.deformed[fusion.head_landmarks] + moved,
                                     iterations=fusion.iterations).vertices[:k]
        out[i, S] = w * VS + (1.0 - w) * np.einsum("kc,kcd->kd", bary, X[corners])
    return out
