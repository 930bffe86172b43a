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
from bemap.mesh.topology import boundary_loops
from bemap.metrics.distortion import triangle_quality
from bemap.operators.geometry import corner_angles, face_areas, fold_faces
from bemap.parameterization import DiskMap

__all__ = ["RIMS", "Remesh", "boundary_radius", "disk_lattice", "locate_points",
           "points_inside_boundary", "remesh", "remesh_quality"]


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


#: how far inside the domain's rim the lattice stops when the rim is the circle (`disk_lattice`),
#: in lattice spacings: the strip to the rim is then 0.5-1.4 spacings wide
RIM_MARGIN = 0.5

#: the rims `disk_lattice` and `remesh` lay: the paper's clipped lattice, or the unit circle itself
RIMS = ("lattice", "circle")


def boundary_radius(uv: FloatArray, boundary: IndexArray, angles: FloatArray) -> FloatArray:
    """(k,) the radius at each of `angles` of a disk map's boundary polygon (its boundary
    vertices `boundary` at `uv`, star-shaped about the origin): where the ray at that
    angle meets the chord between the two boundary vertices around it."""
    B = np.asarray(boundary, dtype=np.int64)
    ang = np.arctan2(uv[B, 1], uv[B, 0])
    order = np.argsort(ang)
    Bs, As = B[order], ang[order]
    a = np.asarray(angles, dtype=np.float64)
    k = np.searchsorted(As, np.arctan2(np.sin(a), np.cos(a))) % len(Bs)
    p0, p1 = uv[Bs[k - 1]], uv[Bs[k]]
    d = np.column_stack([np.cos(a), np.sin(a)])
    e = p1 - p0
    den = d[:, 0] * e[:, 1] - d[:, 1] * e[:, 0]
    return np.asarray((p0[:, 0] * e[:, 1] - p0[:, 1] * e[:, 0]) / den)


#: the factor that moves a point on a boundary chord a hair inside it (point location misses
#: points exactly on the chords)
_INSIDE = 1.0 - 1e-9


def points_inside_boundary(uv: FloatArray, boundary: IndexArray, angles: FloatArray
                           ) -> FloatArray:
    """(k, 2) the points at `angles` on a disk map's boundary polygon (`boundary_radius`),
    moved `_INSIDE` towards the centre, where point location finds them."""
    a = np.asarray(angles, dtype=np.float64)
    r = boundary_radius(uv, boundary, a) * _INSIDE
    return np.column_stack([np.cos(a), np.sin(a)]) * r[:, None]


def _lattice(n_vertices: int) -> tuple[FloatArray, IndexArray, float]:
    """Equilateral lattice points covering [-1, 1]^2, its triangles and its spacing."""
    h = float(np.sqrt(2.0 * np.pi / (np.sqrt(3.0) * n_vertices)))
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
    return np.column_stack([x.ravel(), y.ravel()]), T, h


def _zip_loops(Q: FloatArray, inner: IndexArray, outer: IndexArray) -> IndexArray:
    """(p + q, 3) counter-clockwise triangles joining two loops of points `Q` around the
    origin, each in counter-clockwise order from about the same angle: walking round, the
    loop whose next vertex makes the shorter new edge advances, unless that triangle would
    turn over (the classic stitch; a walk of p + q steps, a few thousand at a million
    vertices)."""
    p, q = inner.size, outer.size
    A, B = Q[np.r_[inner, inner[0]]], Q[np.r_[outer, outer[0]]]
    ia, ib = np.r_[inner, inner[0]], np.r_[outer, outer[0]]

    def ccw(u: FloatArray, v: FloatArray, w: FloatArray) -> float:
        return float((v[0] - u[0]) * (w[1] - u[1]) - (v[1] - u[1]) * (w[0] - u[0]))

    out = np.empty((p + q, 3), dtype=np.int64)
    i = j = 0
    for t in range(p + q):
        take_inner = i < p
        if i < p and j < q:
            take_inner = (float(np.sum((A[i + 1] - B[j]) ** 2))
                          <= float(np.sum((B[j + 1] - A[i]) ** 2)))
            if take_inner and ccw(A[i], B[j], A[i + 1]) <= 0.0:
                take_inner = False
            elif not take_inner and ccw(A[i], B[j], B[j + 1]) <= 0.0:
                take_inner = True
        out[t] = (ia[i], ib[j], ia[i + 1]) if take_inner else (ia[i], ib[j], ib[j + 1])
        i, j = (i + 1, j) if take_inner else (i, j + 1)
    return out


def disk_lattice(n_vertices: int, *, rim: str = "lattice",
                 radius: Any = None) -> tuple[FloatArray, IndexArray]:
    """A triangular lattice of about `n_vertices` points in the unit disk.

    Parameters
    ----------
    n_vertices : int
        About how many points over the whole unit disk (at least 7).
    rim : {"lattice", "circle"}
        ``"lattice"``: the lattice triangles with all three points in the disk (the paper's
        Section 5.1), whose outline is a staircase; ``"circle"``: the lattice stops
        `RIM_MARGIN` spacings inside the rim and a ring of points on the rim itself, a
        spacing apart, is joined to it by a strip of triangles, so the outline is the
        circle (pulled back, the surface's own boundary).
    radius : callable, optional
        ``angles (k,) -> (k,)``: the domain's radius at each angle, for a domain star-shaped
        about the origin (a disk map's boundary polygon, `boundary_radius`); the unit
        circle by default. Used with ``rim="circle"``; the ring is laid on it.

    Returns
    -------
    points : (k, 2) float array
        Lattice points inside the domain (and, with ``rim="circle"``, the ring on it).
    triangles : (t, 3) int array
        Counter-clockwise triangles: equilateral ones and, with ``rim="circle"``, the
        strip to the ring.

    Raises
    ------
    ValueError
        If `n_vertices` < 7 or `rim` is not one of `RIMS`.

    Examples
    --------
    >>> P, T = disk_lattice(1000)
    >>> 900 < len(P) < 1100
    True
    >>> P, T = disk_lattice(1000, rim="circle")
    >>> round(float(np.linalg.norm(P[-1])), 12)
    1.0
    """
    if n_vertices < 7:
        raise ValueError(f"n_vertices must be at least 7, got {n_vertices}")
    if rim not in RIMS:
        raise ValueError(f"rim must be one of {RIMS}, got {rim!r}")
    P, T, h = _lattice(n_vertices)
    r = np.sqrt(np.einsum("pd,pd->p", P, P))
    if rim == "lattice":
        inside = r < 1.0
    else:
        edge = (np.ones(len(P)) if radius is None
                else np.asarray(radius(np.arctan2(P[:, 1], P[:, 0])), dtype=np.float64))
        inside = r < edge - RIM_MARGIN * h
    T = T[inside[T].all(axis=1)]
    used = np.unique(T)
    new = np.full(len(P), -1, dtype=np.int64)
    new[used] = np.arange(used.size)
    P, T = P[used], new[T].astype(np.int64)
    if rim == "lattice":
        return P, T
    m = max(round(2.0 * np.pi / h), 8)
    ring_angle = -np.pi + 2.0 * np.pi * (np.arange(m) + 0.5) / m
    ring_r = (np.ones(m) if radius is None
              else np.asarray(radius(ring_angle), dtype=np.float64))
    ring = np.column_stack([np.cos(ring_angle), np.sin(ring_angle)]) * ring_r[:, None]
    if len(T) == 0:     # too few points for a lattice inside the margin: a fan from the centre
        k = np.arange(m)
        return np.vstack([[0.0, 0.0], ring]), np.column_stack([np.zeros(m, np.int64), 1 + k,
                                                               1 + (k + 1) % m])
    # the lattice's outline, counter-clockwise like its triangles, from its vertex nearest
    # the angle -pi: the clipped lattice of a star-shaped domain is star-shaped, each
    # outline edge turning round the centre
    (loop,) = boundary_loops(TriMesh(np.column_stack([P, np.zeros(len(P))]), T))
    angle = np.arctan2(P[loop, 1], P[loop, 0])
    loop = np.roll(loop, -int(np.argmin(angle)))
    if not (np.diff(np.arctan2(P[loop, 1], P[loop, 0])) > 0).all():
        raise MeshError("the lattice's outline is not star-shaped about the disk's centre; "
                        "use rim='lattice' or more vertices")
    Q = np.vstack([P, ring])
    return Q, np.concatenate([T, _zip_loops(Q, loop, len(P) + np.arange(m))])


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


def remesh(disk_map: DiskMap, *, n_vertices: int | None = None, rim: str = "lattice"
           ) -> Remesh:
    """Remesh a surface by pulling a uniform disk lattice back through its disk map.

    Parameters
    ----------
    disk_map : DiskMap
        A fold-free disk map of the surface (e.g. `balanced_disk_map`).
    n_vertices : int, optional
        Approximate vertex count of the lattice over the whole disk (default: the
        surface's vertex count).
    rim : {"lattice", "circle"}
        ``"lattice"``: the lattice triangles whose three points fall inside the map, as the
        paper's Section 5.1 does (a staircase outline inside the surface's: on the Lion the
        fairest triangles, corners of 26 degrees and more); ``"circle"``: the lattice stops
        half a spacing inside the map's boundary polygon and a ring of vertices on the
        polygon (on the surface's boundary, pulled back) is joined to it, so the remesh has
        the surface's outline (its strip's corners reach 6 degrees on the Lion, where the
        map stretches along the boundary).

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
    def radius(a: FloatArray) -> FloatArray:   # the ring where point location finds it
        return boundary_radius(disk_map.uv, disk_map.boundary, a) * _INSIDE
    P, T = disk_lattice(n, rim=rim, radius=radius)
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
