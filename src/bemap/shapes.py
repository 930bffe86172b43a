"""Synthetic surfaces bemap generates itself (demo inputs and test oracles).

All are topological disks built from a polar point set in the unit disk,
Delaunay-triangulated in the plane (so the planar mesh is Delaunay) and lifted
by a height function. They are bemap's own data: no external mesh is shipped.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import Delaunay

from bemap._typing import FloatArray
from bemap.mesh.core import TriMesh

__all__ = ["bumpy_cap", "hemisphere", "planar_disk", "polar_disk_points", "relief", "rough_disk",
           "triangulate"]


def polar_disk_points(rings: int, *, jitter: float = 0.0, rng: int | None = 0) -> FloatArray:
    """(n, 2) centre plus ``6k`` points on ring ``k / rings``, k = 1..rings.

    Interior points are jittered by up to ``jitter / rings``; the outer ring stays
    on the unit circle.
    """
    if rings < 2:
        raise ValueError(f"rings must be >= 2, got {rings}")
    k = np.arange(1, rings + 1)
    r = np.repeat(k / rings, 6 * k)
    t = np.concatenate([2 * np.pi * (np.arange(6 * i) + 0.5 * (i % 2)) / (6 * i) for i in k])
    P = np.vstack([[0.0, 0.0], np.column_stack([r * np.cos(t), r * np.sin(t)])])
    if jitter:
        gen = np.random.default_rng(rng)
        inner = np.linalg.norm(P, axis=1) < 1 - 1e-9
        P[inner] += gen.uniform(-jitter, jitter, (int(inner.sum()), 2)) / rings
    return P


def triangulate(P: FloatArray) -> np.ndarray:
    """(m, 3) Delaunay triangles of planar points `P` (k, 2), each counter-clockwise.

    Examples
    --------
    >>> triangulate(np.array([[0., 0.], [1., 0.], [0., 1.]])).shape
    (1, 3)
    """
    F = Delaunay(P).simplices.astype(np.int64)
    a, b, c = P[F[:, 0]], P[F[:, 1]], P[F[:, 2]]
    cw = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]) < 0
    F[cw] = F[cw][:, [0, 2, 1]]
    return F


def planar_disk(rings: int = 12, *, jitter: float = 0.0, rng: int | None = 0) -> TriMesh:
    """The unit disk itself, z = 0 (a conformal map of it has zero angle distortion).

    Examples
    --------
    >>> planar_disk(rings=4).n_vertices
    61
    """
    P = polar_disk_points(rings, jitter=jitter, rng=rng)
    return TriMesh(np.column_stack([P, np.zeros(len(P))]), triangulate(P))


def hemisphere(rings: int = 12, *, jitter: float = 0.0, rng: int | None = 0) -> TriMesh:
    """Upper unit hemisphere, vertices placed by the equal-area azimuthal projection."""
    P = polar_disk_points(rings, jitter=jitter, rng=rng)
    F = triangulate(P)
    r = np.linalg.norm(P, axis=1)
    # Lambert: planar radius r in [0, 1] -> polar angle phi with r = sqrt(2) sin(phi/2) scaled
    phi = 2.0 * np.arcsin(np.clip(r / np.sqrt(2.0), 0.0, 1.0))
    scale = np.divide(np.sin(phi), r, out=np.ones_like(r), where=r > 0)
    return TriMesh(np.column_stack([P * scale[:, None], np.cos(phi)]), F)


def bumpy_cap(rings: int = 12, *, height: float = 0.6, jitter: float = 0.2,
              rng: int | None = 0) -> TriMesh:
    """A cap with a tall off-centre bump: strongly area-distorted by a conformal map.

    Examples
    --------
    >>> m = bumpy_cap(rings=5)
    >>> m.euler_characteristic
    1
    """
    P = polar_disk_points(rings, jitter=jitter, rng=rng)
    F = triangulate(P)
    x, y = P[:, 0], P[:, 1]
    z = height * np.exp(-((x - 0.25) ** 2 + (y + 0.1) ** 2) / 0.08) + 0.2 * (1 - x * x - y * y)
    return TriMesh(np.column_stack([P, z]), F)


def relief(rings: int = 40, *, rng: int | None = 0) -> TriMesh:
    """bemap's demo surface: a face-like relief (brows, eye sockets, nose, lips, chin).

    A height field over the unit disk made of Gaussian features, so its conformal
    map has strong area distortion at the nose and a balanced map is worth having.
    """
    P = polar_disk_points(rings, jitter=0.25, rng=rng)
    F = triangulate(P)
    x, y = P[:, 0] * 0.8, P[:, 1]

    def g(cx: float, cy: float, sx: float, sy: float) -> FloatArray:
        return np.exp(-(((x - cx) / sx) ** 2 + ((y - cy) / sy) ** 2))

    z = (0.35 * (1 - x * x - 0.6 * y * y)          # head curvature
         + 0.55 * g(0.0, -0.05, 0.10, 0.28)         # nose ridge
         + 0.25 * g(0.0, -0.28, 0.14, 0.08)         # nose tip / nostrils
         - 0.18 * g(-0.30, 0.22, 0.14, 0.09)        # eye sockets
         - 0.18 * g(0.30, 0.22, 0.14, 0.09)
         + 0.10 * g(-0.30, 0.38, 0.20, 0.05)        # brows
         + 0.10 * g(0.30, 0.38, 0.20, 0.05)
         + 0.12 * g(0.0, -0.52, 0.22, 0.05)         # lips
         + 0.08 * g(0.0, -0.80, 0.25, 0.10))        # chin
    return TriMesh(np.column_stack([P, z]), F)


def rough_disk(rings: int = 8, *, roughness: float = 0.2, rng: int | None = 0) -> TriMesh:
    """A scan-like disk: strongly jittered points with Gaussian height noise.

    Far from Delaunay in 3D (with ``roughness=0.2`` about 17 % of the edges have
    negative cotangent weights, as on the real face scans), so cotangent-harmonic
    maps of it fold. The test bed of the fold-free default.

    Examples
    --------
    >>> rough_disk(6).n_faces
    216
    """
    P = polar_disk_points(rings, jitter=0.45, rng=rng)
    z = roughness * np.random.default_rng(rng).normal(size=len(P))
    return TriMesh(np.column_stack([P, z]), triangulate(P))
