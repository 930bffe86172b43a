"""Per-face geometry: corner angles, face frames and Beltrami coefficients, against oracles."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from bemap.mesh.checks import require_disk
from bemap.mesh.core import TriMesh
from bemap.operators import beltrami_coefficients, corner_angles, face_frames
from bemap.parameterization._system import DiskSystem
from bemap.shapes import bumpy_cap

coords = arrays(np.float64, (6, 3), elements=st.floats(-10, 10))


def _law_of_cosines(P: np.ndarray) -> np.ndarray:
    """(m, 3) angles of the triangles P (m, 3, d) from their side lengths."""
    side = [np.linalg.norm(P[:, (c + 2) % 3] - P[:, (c + 1) % 3], axis=1) for c in range(3)]
    out = np.empty((len(P), 3))
    for c in range(3):
        a, b, o = side[(c + 1) % 3], side[(c + 2) % 3], side[c]
        out[:, c] = np.arccos(np.clip((a * a + b * b - o * o) / (2 * a * b), -1, 1))
    return out


@settings(max_examples=50, deadline=None)
@given(V=coords, planar=st.booleans())
def test_corner_angles_are_those_of_the_law_of_cosines(V, planar):
    V = V[:, :2] if planar else V
    F = np.array([[0, 1, 2], [3, 4, 5], [1, 4, 2]])
    P = V[F]
    e = np.linalg.norm(np.roll(P, -1, axis=1) - P, axis=2)
    a, b = P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]
    area2 = (np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]) if planar else
             np.linalg.norm(np.cross(a, b), axis=1))
    # well-shaped triangles only: the law of cosines loses digits on slivers
    keep = (e.min(axis=1) > 1e-2) & (area2 > 1e-2 * e.max(axis=1) ** 2)
    ang = corner_angles(V, F)
    assert np.allclose(ang[keep].sum(axis=1), np.pi, atol=1e-12)
    assert np.allclose(ang[keep], _law_of_cosines(P)[keep], atol=1e-7)


def test_the_mesh_keeps_its_corner_angles_read_only():
    m = bumpy_cap(rings=8)
    assert np.array_equal(m.corner_angles, corner_angles(m.vertices, m.faces))
    assert m.corner_angles is m.corner_angles
    with pytest.raises(ValueError):
        m.corner_angles[0, 0] = 0.0


def test_beltrami_coefficients_with_precomputed_frames_are_the_same():
    m = bumpy_cap(rings=8)
    rng = np.random.default_rng(3)
    uv = m.vertices[:, :2] + 0.01 * rng.standard_normal((m.n_vertices, 2))
    frames = face_frames(m.vertices, m.faces)
    p1, p2, _ = frames
    assert np.all(p1.imag == 0) and np.all(p1.real > 0) and np.all(p2.imag > 0)
    assert np.array_equal(beltrami_coefficients(m.vertices, m.faces, uv, frames=frames),
                          beltrami_coefficients(m.vertices, m.faces, uv))


def test_a_similarity_of_a_planar_mesh_has_no_beltrami_coefficient():
    base = bumpy_cap(rings=6)
    m = TriMesh(np.column_stack([base.vertices[:, :2], np.zeros(base.n_vertices)]), base.faces)
    z = (m.vertices[:, 0] + 1j * m.vertices[:, 1]) * (2.0 - 1.5j) + 0.3
    mu = beltrami_coefficients(m.vertices, m.faces, np.column_stack([z.real, z.imag]),
                               frames=face_frames(m.vertices, m.faces))
    assert np.abs(mu).max() < 1e-12


def test_the_stretch_matrix_is_symmetric():
    # grad E_S = 2 L_G f with G = (K + K^T) sq / 2 = K sq only because K is symmetric
    m = bumpy_cap(rings=8)
    K = DiskSystem(m, require_disk(m), backend="scipy")._stretch
    assert abs(K - K.T).max() == 0.0


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), rings=st.integers(2, 6))
def test_the_maps_own_measures_are_the_metrics_numbers(seed, rings):
    """map_measures (what the solvers steer by) and distortion_summary (what users read)
    agree on any map, folded or not: one formula each for (4.1) and (4.2)."""
    from bemap.metrics import distortion_summary
    from bemap.operators import map_measures

    mesh = bumpy_cap(rings)
    uv = np.random.default_rng(seed).normal(size=(mesh.n_vertices, 2))
    mine, theirs = map_measures(mesh, uv), distortion_summary(mesh, uv)
    assert mine["angle_mean"] == pytest.approx(theirs["angle_mean"], rel=1e-12)
    assert mine["area_sd"] == pytest.approx(theirs["area_sd"], rel=1e-12)
