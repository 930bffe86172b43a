"""Remeshing through a disk map (Section 5.1).

A regular lattice of near-equilateral triangles with uniform sampling is laid
over the unit disk, each lattice point is located in the disk map's triangles,
and the lattice triangles whose three points fall inside the image are pulled
back to the surface through barycentric coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.errors import InvalidMeshArrayError, MeshError
from bemap.mesh.core import TriMesh, extreme_exponent, unit_scaled
from bemap.metrics.distortion import triangle_quality
from bemap.operators.geometry import corner_angles, face_areas, fold_faces
from bemap.parameterization import DiskMap

__all__ = ["Remesh", "disk_lattice", "locate_points", "remesh", "remesh_quality"]


@dataclass(frozen=True)
class Remesh:
    """A surface remeshed through its disk map.

    Attributes
    ----------
    mesh : TriMesh
        The new surface mesh (k vertices on the input surface).
    uv : (k, 2) float array
        The lattice points in the disk.
    source_faces : (k,) int array
        The input face holding each new vertex.
    barycentric : (k, 3) float array
        Its barycentric coordinates in that face.
    method : str
        The disk map's method.
    beta : float or None
        The disk map's beta (None for a method that has none).
    """

    mesh: TriMesh
    uv: FloatArray
    source_faces: IndexArray
    barycentric: FloatArray
    method: str
    beta: float | None


def disk_lattice(n_vertices: int) -> tuple[FloatArray, IndexArray]:
    """A triangular lattice of about `n_vertices` points in the unit disk.

    Returns
    -------
    points : (k, 2) float array
        Lattice points with ``|p| < 1``.
    triangles : (t, 3) int array
        Counter-clockwise equilateral lattice triangles with all three points in the disk.

    Raises
    ------
    ValueError
        If `n_vertices` < 7.

    Examples
    --------
    >>> P, T = disk_lattice(1000)
    >>> 900 < len(P) < 1100
    True
    """
    if n_vertices < 7:
        raise ValueError(f"n_vertices must be at least 7, got {n_vertices}")
    h = np.sqrt(2.0 * np.pi / (np.sqrt(3.0) * n_vertices))
    J = int(np.ceil(1.0 / (h * np.sqrt(3.0) / 2.0))) + 1
    K = int(np.ceil(1.0 / h)) + 2
    ii, jj = np.meshgrid(np.arange(-K, K + 1), np.arange(-J, J + 1), indexing="xy")
    x = (ii + 0.5 * (jj % 2)) * h
    y = jj * (np.sqrt(3.0) / 2.0) * h
    ny, nx = ii.shape
    idx = np.arange(ii.size).reshape(ny, nx)
    a, b = idx[:-1, :-1], idx[:-1, 1:]       # row j: (i, j), (i+1, j)
    c, d = idx[1:, :-1], idx[1:, 1:]         # row j+1: (i, j+1), (i+1, j+1)
    even = (jj[:-1, :-1] % 2 == 0)
    up = np.where(even[..., None], np.stack([a, b, c], -1), np.stack([a, b, d], -1))
    down = np.where(even[..., None], np.stack([b, d, c], -1), np.stack([a, d, c], -1))
    T = np.concatenate([up.reshape(-1, 3), down.reshape(-1, 3)])
    P = np.column_stack([x.ravel(), y.ravel()])
    inside = np.einsum("pd,pd->p", P, P) < 1.0
    T = T[inside[T].all(axis=1)]
    used = np.unique(T)
    new = np.full(len(P), -1, dtype=np.int64)
    new[used] = np.arange(used.size)
    return P[used], new[T].astype(np.int64)


def locate_points(uv: FloatArray, faces: IndexArray, points: FloatArray
                  ) -> tuple[IndexArray, FloatArray]:
    """Find the triangle of a fold-free planar map holding each point.

    Uses matplotlib's trapezoid-map point location (C++, O(log m) per point).

    Parameters
    ----------
    uv : (n, 2) float array
        A fold-free planar triangulation (e.g. a disk map).
    faces : (m, 3) int array
    points : (k, 2) float array

    Returns
    -------
    face_index : (k,) int array
        -1 for points outside the map.
    barycentric : (k, 3) float array
        Barycentric coordinates in that face (NaN where outside).

    Raises
    ------
    InvalidMeshArrayError
        If the map is folded, so that its triangles overlap.
    """
    from matplotlib.tri import TrapezoidMapTriFinder, Triangulation

    U = np.asarray(uv, dtype=np.float64)
    F = np.asarray(faces, dtype=np.int64)
    folded = fold_faces(U, F)
    if folded.size:
        raise InvalidMeshArrayError(
            f"expected a fold-free map for point location, found {folded.size} folded faces, "
            f"first: {folded[:5].tolist()}; compute a fold-free map first", faces=folded)
    try:
        finder = TrapezoidMapTriFinder(Triangulation(U[:, 0], U[:, 1], F))
    except (RuntimeError, ValueError) as exc:
        raise InvalidMeshArrayError(f"the map's triangles are not a valid triangulation: {exc}"
                                    ) from None
    Q = np.asarray(points, dtype=np.float64)
    tri = np.asarray(finder(Q[:, 0], Q[:, 1]), dtype=np.int64)
    bary = np.full((len(Q), 3), np.nan)
    ok = tri >= 0
    A, B, C = (U[F[tri[ok], k]] for k in range(3))
    v0, v1, v2 = B - A, C - A, Q[ok] - A
    den = v0[:, 0] * v1[:, 1] - v0[:, 1] * v1[:, 0]
    l1 = (v2[:, 0] * v1[:, 1] - v2[:, 1] * v1[:, 0]) / den
    l2 = (v0[:, 0] * v2[:, 1] - v0[:, 1] * v2[:, 0]) / den
    bary[ok] = np.column_stack([1.0 - l1 - l2, l1, l2])
    return tri, bary


def remesh(disk_map: DiskMap, *, n_vertices: int | None = None) -> Remesh:
    """Remesh a surface by pulling a uniform disk lattice back through its disk map.

    Parameters
    ----------
    disk_map : DiskMap
        A fold-free disk map of the surface (e.g. `balanced_disk_map`).
    n_vertices : int, optional
        Approximate vertex count of the lattice over the whole disk (default: the
        surface's vertex count).

    Returns
    -------
    Remesh

    Raises
    ------
    InvalidMeshArrayError
        If the map is folded.
    MeshError
        If no lattice triangle falls inside the map.

    References
    ----------
    Section 5.1 of the paper in ``shared/paper``.

    Examples
    --------
    >>> from bemap.parameterization import balanced_disk_map
    >>> from bemap.shapes import bumpy_cap
    >>> r = remesh(balanced_disk_map(bumpy_cap(10)), n_vertices=300)
    >>> r.mesh.n_faces > 400
    True
    """
    mesh = disk_map.mesh
    n = mesh.n_vertices if n_vertices is None else int(n_vertices)
    P, T = disk_lattice(n)
    tri, bary = locate_points(disk_map.uv, mesh.faces, P)
    T = T[(tri[T] >= 0).all(axis=1)]
    if len(T) == 0:
        raise MeshError("no lattice triangle falls inside the disk map; raise n_vertices")
    used = np.unique(T)
    new = np.full(len(P), -1, dtype=np.int64)
    new[used] = np.arange(used.size)
    src = tri[used]
    w = bary[used]
    X = np.einsum("kc,kcd->kd", w, mesh.vertices[mesh.faces[src]])
    return Remesh(TriMesh(X, new[T]), P[used], src, w, disk_map.method, disk_map.beta)


def remesh_quality(mesh: TriMesh) -> dict[str, Any]:
    """Triangle-quality statistics of a mesh (Section 5.1, Fig. 5.1).

    Keys: ``quality_mean`` (Q in mesh length units), ``quality_rel_mean``
    (Q / mean edge length), ``angle_sd`` (SD of all corner angles, degrees;
    0 for equilateral), ``angle_min``, ``area_cv`` (SD / mean of face areas),
    ``n_vertices``, ``n_faces``.
    """
    e = extreme_exponent(mesh)   # a mesh in units of 1e200: exactly scaled, no overflow
    V = unit_scaled(mesh).vertices
    Q, Qr = triangle_quality(V, mesh.faces)
    Q = np.ldexp(Q, e)
    ang = np.degrees(corner_angles(V, mesh.faces))
    a = face_areas(V, mesh.faces)
    return {"n_vertices": mesh.n_vertices, "n_faces": mesh.n_faces,
            "quality_mean": float(Q.mean()), "quality_rel_mean": float(Qr.mean()),
            "angle_sd": float(ang.std(ddof=1)), "angle_min": float(ang.min()),
            "area_cv": float(a.std(ddof=1) / a.mean())}
