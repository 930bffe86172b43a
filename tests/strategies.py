"""Hypothesis strategies that build valid meshes, not random index soup."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from bemap.mesh import TriMesh
from bemap.shapes import polar_disk_points, triangulate


@st.composite
def disk_meshes(draw, min_rings: int = 3, max_rings: int = 6) -> TriMesh:
    """Jittered polar disk, Delaunay-triangulated, lifted to a random smooth cap."""
    rings = draw(st.integers(min_rings, max_rings))
    seed = draw(st.integers(0, 2**31 - 1))
    P = polar_disk_points(rings, jitter=0.3, rng=seed)
    F = triangulate(P)
    a, b, c = (draw(st.floats(-0.8, 0.8)) for _ in range(3))
    z = a * P[:, 0] ** 2 + b * P[:, 1] ** 2 + c * P[:, 0] * P[:, 1]
    return TriMesh(np.column_stack([P, z]), F)


@st.composite
def similarity_transforms(draw):
    """(scale, rotation (3, 3), translation (3,)) with a proper rotation."""
    s = draw(st.floats(0.05, 20.0))
    q = np.array([draw(st.floats(-1, 1)) for _ in range(4)])
    if np.linalg.norm(q) < 1e-3:
        q = np.array([1.0, 0, 0, 0])
    w, x, y, z = q / np.linalg.norm(q)
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    t = np.array([draw(st.floats(-10, 10)) for _ in range(3)])
    return s, R, t
