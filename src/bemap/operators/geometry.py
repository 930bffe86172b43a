"""Per-face and per-corner geometry, vectorised over all faces."""

from __future__ import annotations

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.mesh.core import TriMesh, corner_angles, corner_coordinates

__all__ = [
    "angle_differences",
    "beltrami_coefficients",
    "closest_surface_points",
    "corner_angles",
    "corner_dots",
    "count_folds",
    "face_areas",
    "face_frames",
    "face_normals",
    "facing_rotation",
    "fold_faces",
    "map_measures",
    "signed_areas",
    "vertex_area_ratios",
    "vertex_normals",
]


def face_areas(vertices: FloatArray, faces: IndexArray) -> FloatArray:
    """(m,) unsigned face areas of a 2D or 3D mesh.

    Examples
    --------
    >>> face_areas(np.array([[0., 0.], [1., 0.], [0., 1.]]), np.array([[0, 1, 2]])).tolist()
    [0.5]
    """
    if np.asarray(vertices).shape[1] == 2:
        return np.abs(signed_areas(vertices, faces))
    P = corner_coordinates(vertices, faces)
    a = [q - p for q, p in zip(P[1], P[0], strict=True)]
    b = [r - p for r, p in zip(P[2], P[0], strict=True)]
    # np.cross and np.linalg.norm of (m, 3) rows, bit for bit
    cx = a[1] * b[2] - a[2] * b[1]
    cy = a[2] * b[0] - a[0] * b[2]
    cz = a[0] * b[1] - a[1] * b[0]
    return 0.5 * np.sqrt(cx * cx + cy * cy + cz * cz)


def face_normals(vertices: FloatArray, faces: IndexArray, *, unit: bool = True) -> FloatArray:
    """(m, 3) face normals of a 3D mesh, by the right-hand rule on each face's corners.

    Unit length by default; with ``unit=False`` their length is twice the face's area
    (their sum over a region is its area-weighted normal direction).

    Examples
    --------
    >>> face_normals(np.array([[0., 0, 0], [2, 0, 0], [0, 2, 0]]), np.array([[0, 1, 2]])).tolist()
    [[0.0, 0.0, 1.0]]
    """
    V = np.asarray(vertices, dtype=np.float64)
    F = np.asarray(faces)
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    if unit:
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    return n


def vertex_normals(vertices: FloatArray, faces: IndexArray) -> FloatArray:
    """(n, 3) unit vertex normals: the area-weighted mean of the incident face normals.

    A vertex on no face (or whose faces cancel) gets (0, 0, 1).

    Examples
    --------
    >>> V = np.array([[0., 0, 0], [1, 0, 0], [0, 1, 0]])
    >>> vertex_normals(V, np.array([[0, 1, 2]])).tolist()
    [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]
    """
    V = np.asarray(vertices, dtype=np.float64)
    F = np.asarray(faces)
    fn = face_normals(V, F, unit=False)
    idx = F.ravel()
    N = np.column_stack([np.bincount(idx, np.repeat(fn[:, d], 3), len(V)) for d in range(3)])
    norm = np.linalg.norm(N, axis=1, keepdims=True)
    out = np.where(norm > 0, N / np.maximum(norm, 1e-300), [0.0, 0.0, 1.0])
    return out


def facing_rotation(vertices: FloatArray, faces: IndexArray, *,
                    view: FloatArray | None = None) -> FloatArray:
    """(3, 3) rotation that turns a surface to face +z with +y up (glTF's default view).

    Its rows are the surface's right, up and view directions: a camera at
    ``centre + t * R[2]`` with view-up ``R[1]`` sees it from the front.

    `view` is the direction the surface looks (default: its area-weighted mean normal,
    right for an open face); up is world +y made orthogonal to it (world +z where
    +y is along the view).
    """
    d = np.asarray(view, dtype=np.float64) if view is not None else \
        face_normals(vertices, faces, unit=False).sum(axis=0)
    z = d / max(float(np.linalg.norm(d)), 1e-300)
    up = np.array([0.0, 1.0, 0.0]) if abs(z[1]) < 0.9 else np.array([0.0, 0.0, 1.0])
    y = up - (up @ z) * z
    y /= np.linalg.norm(y)
    return np.array([np.cross(y, z), y, z])



def signed_areas(uv: FloatArray, faces: IndexArray) -> FloatArray:
    """(m,) signed areas of the planar triangles ``uv[faces]`` (positive = counter-clockwise).

    Examples
    --------
    >>> signed_areas(np.array([[0., 0.], [1., 0.], [0., 1.]]), np.array([[0, 2, 1]])).tolist()
    [-0.5]
    """
    U = np.asarray(uv, dtype=np.float64)
    F = np.asarray(faces)
    # contiguous coordinate and corner columns gathered with np.take: the same arithmetic
    # as row gathers of (n, 2) uv, in a third of the time (fold checks run per trial step;
    # each difference is taken as its gather arrives, which `corner_coordinates` would not)
    u, v = np.ascontiguousarray(U[:, 0]), np.ascontiguousarray(U[:, 1])
    i, j, k = (np.ascontiguousarray(F[:, c]) for c in range(3))
    ui, vi = np.take(u, i), np.take(v, i)
    ax, ay = np.take(u, j) - ui, np.take(v, j) - vi
    bx, by = np.take(u, k) - ui, np.take(v, k) - vi
    return 0.5 * (ax * by - ay * bx)


def corner_dots(vertices: FloatArray, faces: IndexArray) -> FloatArray:
    """(m, 3) dot product of the two edge vectors leaving each corner."""
    V = np.asarray(vertices, dtype=np.float64)
    F = np.asarray(faces)
    P = V[F]
    a = np.roll(P, -1, axis=1) - P
    b = np.roll(P, -2, axis=1) - P
    return np.einsum("fcd,fcd->fc", a, b)


def fold_faces(uv: FloatArray, faces: IndexArray) -> IndexArray:
    """Faces with signed area <= 0 relative to the orientation of the whole map.

    The one definition of a fold in bemap: a mirrored map is not "all folded".

    Examples
    --------
    >>> uv = np.array([[0., 0.], [1., 0.], [0., 1.], [1., 1.]])
    >>> fold_faces(uv, np.array([[0, 1, 2], [1, 3, 2], [1, 2, 3]])).tolist()
    [2]
    """
    s = signed_areas(uv, faces)
    return np.flatnonzero(s * (1.0 if s.sum() >= 0 else -1.0) <= 0).astype(np.int64)


def closest_surface_points(vertices: FloatArray, faces: IndexArray, points: FloatArray, *,
                           candidates: int = 8) -> tuple[IndexArray, FloatArray, FloatArray]:
    """The closest point of a triangle mesh to each of `points`: its face and barycentrics.

    The search looks at the faces around the `candidates` vertices nearest each point
    (a KD-tree), which finds the closest point unless the mesh folds back within a few
    edges of it.

    Returns
    -------
    face : (k,) int array
    barycentric : (k, 3) float array
        Non-negative, summing to 1.
    distance : (k,) float array

    Examples
    --------
    >>> V = np.array([[0., 0, 0], [1, 0, 0], [0, 1, 0]])
    >>> f, w, d = closest_surface_points(V, np.array([[0, 1, 2]]), np.array([[0.25, 0.25, 2]]))
    >>> f.tolist(), w.round(6).tolist(), d.tolist()
    ([0], [[0.5, 0.25, 0.25]], [2.0])
    """
    from scipy.spatial import cKDTree

    V = np.asarray(vertices, dtype=np.float64)
    F = np.asarray(faces, dtype=np.int64)
    P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    k = min(candidates, len(V))
    _, near = cKDTree(V).query(P, k=k)
    near = np.asarray(near).reshape(len(P), k)
    # faces around each candidate vertex: a padded (n, d) incidence table
    inc = np.argsort(F.ravel(), kind="stable") // 3
    counts = np.bincount(F.ravel(), minlength=len(V))
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    d = int(counts.max())
    table = np.full((len(V), d), -1, dtype=np.int64)
    slot = np.arange(len(inc)) - np.repeat(start, counts)
    table[np.repeat(np.arange(len(V)), counts), slot] = inc
    cand = table[near].reshape(len(P), -1)                        # (k_points, c)
    valid = cand >= 0
    cand = np.where(valid, cand, 0)
    A, B, C = (V[F[cand, j]] for j in range(3))                    # (k_points, c, 3)
    X = P[:, None, :]
    # the projection onto each triangle's plane, then clamped to the triangle's edges
    e0, e1, q = B - A, C - A, X - A
    d00 = np.einsum("pcd,pcd->pc", e0, e0)
    d01 = np.einsum("pcd,pcd->pc", e0, e1)
    d11 = np.einsum("pcd,pcd->pc", e1, e1)
    d20 = np.einsum("pcd,pcd->pc", q, e0)
    d21 = np.einsum("pcd,pcd->pc", q, e1)
    den = np.maximum(d00 * d11 - d01 * d01, 1e-300)
    v = (d11 * d20 - d01 * d21) / den
    w = (d00 * d21 - d01 * d20) / den
    bary = np.stack([1 - v - w, v, w], axis=-1)
    inside = (bary >= 0).all(axis=-1)
    best_pt = np.einsum("pck,pckd->pcd", bary, np.stack([A, B, C], axis=2))
    best_bary = bary
    dist = np.where(inside, np.linalg.norm(X - best_pt, axis=-1), np.inf)
    corners = np.stack([A, B, C], axis=2)
    for i, j in ((0, 1), (1, 2), (2, 0)):   # the three edges of every candidate
        a, b = corners[:, :, i], corners[:, :, j]
        ab = b - a
        t = np.clip(np.einsum("pcd,pcd->pc", X - a, ab)
                    / np.maximum(np.einsum("pcd,pcd->pc", ab, ab), 1e-300), 0.0, 1.0)
        pt = a + t[..., None] * ab
        de = np.linalg.norm(X - pt, axis=-1)
        better = (de < dist) & ~inside
        be = np.zeros_like(bary)
        be[..., i] = 1 - t
        be[..., j] = t
        dist = np.where(better, de, dist)
        best_bary = np.where(better[..., None], be, best_bary)
    dist = np.where(valid, dist, np.inf)
    pick = np.argmin(dist, axis=1)
    rows = np.arange(len(P))
    wts = np.clip(best_bary[rows, pick], 0.0, 1.0)
    return cand[rows, pick], wts / wts.sum(axis=1, keepdims=True), dist[rows, pick]


def count_folds(uv: FloatArray, faces: IndexArray) -> int:
    """Number of folded faces: ``fold_faces(uv, faces).size``.

    Examples
    --------
    >>> uv = np.array([[0., 0.], [1., 0.], [0., 1.], [1., 1.]])
    >>> count_folds(uv, np.array([[0, 1, 2], [1, 3, 2], [1, 2, 3]]))
    1
    """
    return int(fold_faces(uv, faces).size)


def face_frames(vertices: FloatArray, faces: IndexArray) -> tuple[np.ndarray, np.ndarray,
                                                                  np.ndarray]:
    """Each triangle laid out in its own plane, for `beltrami_coefficients`.

    Returns
    -------
    p1, p2 : (m,) complex arrays
        The second and third corners, the first at 0 and the first edge along the
        real axis (``p1`` real and positive, ``p2`` in the upper half plane).
    det : (m,) complex array
        ``p1 conj(p2) - conj(p1) p2``.
    """
    V = np.asarray(vertices, dtype=np.float64)
    F = np.asarray(faces)
    e1 = V[F[:, 1]] - V[F[:, 0]]
    e2 = V[F[:, 2]] - V[F[:, 0]]
    if V.shape[1] == 2:
        e1 = np.column_stack([e1, np.zeros(len(F))])
        e2 = np.column_stack([e2, np.zeros(len(F))])
    l1 = np.linalg.norm(e1, axis=1)
    x = e1 / l1[:, None]
    x2 = np.einsum("ij,ij->i", e2, x)
    y2 = np.linalg.norm(e2 - x2[:, None] * x, axis=1)
    p1 = l1.astype(np.complex128)
    p2 = x2 + 1j * y2
    return p1, p2, p1 * np.conj(p2) - np.conj(p1) * p2


def beltrami_coefficients(vertices: FloatArray, faces: IndexArray, uv: FloatArray, *,
                          frames: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
                          ) -> np.ndarray:
    """(m,) complex Beltrami coefficient mu = f_zbar / f_z of the piecewise-linear map.

    Each 3D triangle is laid out in its own plane (first edge along the real axis,
    third vertex in the upper half plane, `face_frames`; pass them as `frames` when
    several maps of one mesh are measured) and the affine map to its image in `uv`
    is written ``f(p) = a p + b conj(p) + c``; ``mu = b / a``. ``|mu| = 0`` for a
    similarity, ``|mu| < 1`` where the image keeps the face's orientation, ``> 1``
    on a folded face; ``(1 + |mu|) / (1 - |mu|)`` is the face's quasi-conformal
    dilatation. The phase of mu is relative to each face's own frame.

    Examples
    --------
    >>> V = np.array([[0., 0., 0.], [1., 0., 0.], [0., 1., 0.]])
    >>> F = np.array([[0, 1, 2]])
    >>> float(round(abs(beltrami_coefficients(V, F, 2.0 * V[:, :2])[0]), 12))
    0.0
    >>> float(round(abs(beltrami_coefficients(V, F, V[:, :2] * [2.0, 1.0])[0]), 6))  # (K-1)/(K+1)
    0.333333
    """
    F = np.asarray(faces)
    U = np.asarray(uv, dtype=np.float64)
    p1, p2, det = face_frames(vertices, F) if frames is None else frames
    z = np.ascontiguousarray(U[:, 0]) + 1j * np.ascontiguousarray(U[:, 1])
    z0 = np.take(z, np.ascontiguousarray(F[:, 0]))
    q1 = np.take(z, np.ascontiguousarray(F[:, 1])) - z0
    q2 = np.take(z, np.ascontiguousarray(F[:, 2])) - z0
    a = (q1 * np.conj(p2) - np.conj(p1) * q2) / det
    b = (p1 * q2 - q1 * p2) / det
    with np.errstate(divide="ignore", invalid="ignore"):
        return b / a


def vertex_area_ratios(vertices: FloatArray, faces: IndexArray, uv: FloatArray) -> FloatArray:
    """(n,) area ratio (4.2) of a map per vertex: its 1-ring's share of the image area
    (unsigned) over its share of the surface area. The image `uv` is 2D (a disk map) or
    3D (a surface placed on another, as a registration's).

    Examples
    --------
    >>> V = np.array([[0., 0., 0.], [1., 0., 0.], [0., 1., 0.]])
    >>> vertex_area_ratios(V, np.array([[0, 1, 2]]), 3.0 * V[:, :2]).tolist()
    [1.0, 1.0, 1.0]
    """
    F = np.asarray(faces)
    a3 = face_areas(vertices, F)
    a2 = face_areas(uv, F)   # |signed areas| in 2D, bit for bit
    n = int(np.asarray(vertices).shape[0])
    ring3 = np.bincount(F.ravel(), np.repeat(a3 / a3.sum(), 3), n)
    ring2 = np.bincount(F.ravel(), np.repeat(a2 / a2.sum(), 3), n)
    return ring2 / ring3


def angle_differences(angles: FloatArray, uv: FloatArray, faces: IndexArray) -> FloatArray:
    """(m, 3) |angle (4.1) of the surface - angle of the map| at every corner, in radians.

    `angles` are the surface's own corner angles (``TriMesh.corner_angles``).

    Examples
    --------
    >>> V = np.array([[0., 0., 0.], [1., 0., 0.], [0., 1., 0.]])
    >>> F = np.array([[0, 1, 2]])
    >>> float(angle_differences(corner_angles(V, F), 2.0 * V[:, :2], F).max())
    0.0
    """
    return np.abs(np.asarray(angles) - corner_angles(uv, faces))


def map_measures(mesh: TriMesh, uv: FloatArray) -> dict[str, float]:
    """The two measures the maps steer by: ``angle_mean`` (degrees of the mean of (4.1)) and
    ``area_sd`` (SD, ddof 1, of the per-vertex area ratios (4.2)).

    No checks, for the solvers' own use on their own maps; `bemap.metrics`'
    ``distortion_summary`` is the checked report of any map, built on the same two kernels
    (its ``angle_mean`` is the mean of the degrees: equal up to rounding).
    """
    d = angle_differences(mesh.corner_angles, uv, mesh.faces)
    ratios = vertex_area_ratios(mesh.vertices, mesh.faces, uv)
    return {"angle_mean": float(np.degrees(d.mean())), "area_sd": float(ratios.std(ddof=1))}
