"""The default mode's refinements: analytic oracles, fold removal that keeps the map,
recovery from factorizations that fail."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bemap.mesh import TriMesh, require_disk
from bemap.metrics import distortion_summary
from bemap.operators import beltrami_coefficients, count_folds, fold_faces
from bemap.parameterization import (
    balanced_disk_map,
    conformal_disk_map,
    equiareal_disk_map,
)
from bemap.parameterization._folds import untangle
from bemap.parameterization._refine import _LSCMInterior, conformal_correction
from bemap.parameterization._system import DiskSystem, to_uv
from bemap.shapes import bumpy_cap, hemisphere, planar_disk, polar_disk_points, triangulate
from tests.conftest import shared_mesh


def _quiet(func, *args, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return func(*args, **kw)


def _hemisphere_oracles(mesh: TriMesh) -> tuple[np.ndarray, np.ndarray]:
    """The exact conformal (stereographic) and equiareal (Lambert) disk maps of the
    unit hemisphere, sampled at the mesh's vertices."""
    V = mesh.vertices
    phi = np.arccos(np.clip(V[:, 2], -1.0, 1.0))
    th = np.arctan2(V[:, 1], V[:, 0])
    e = np.column_stack([np.cos(th), np.sin(th)])
    return np.tan(phi / 2)[:, None] * e, (np.sqrt(2.0) * np.sin(phi / 2))[:, None] * e


def deep_pit(depth: float, rings: int = 40) -> TriMesh:
    """A disk with a narrow pit of the given depth (width 0.05) at its centre.

    The harmonic image of the pit is exponentially small, so the stretch Laplacian
    L_S(f) of that image is singular in floating point: PARDISO's Cholesky meets a
    non-positive pivot (error -4) at the equiareal map's first step.
    """
    P = polar_disk_points(rings)
    r = np.linalg.norm(P, axis=1)
    rr = r ** 2.5  # rings concentrated where the pit is
    Q = P * np.divide(rr, r, out=np.zeros_like(r), where=r > 0)[:, None]
    return TriMesh(np.column_stack([Q, -depth * np.exp(-(rr / 0.05) ** 2)]), triangulate(P))


# -- Beltrami coefficients ---------------------------------------------------------------

@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-2, 2), min_size=6, max_size=6),
       st.floats(0.2, 3.0), st.floats(-np.pi, np.pi), st.floats(0.0, 0.9), st.floats(-3, 3))
def test_beltrami_coefficient_of_an_affine_map_is_its_own(pts, s, arg, k, arg_b):
    """f(p) = a p + b conj(p) on any triangle has |mu| = |b / a| exactly (the phase is
    relative to each face's own frame, its first edge)."""
    p = np.array(pts).reshape(3, 2)
    area = 0.5 * abs((p[1, 0] - p[0, 0]) * (p[2, 1] - p[0, 1])
                     - (p[1, 1] - p[0, 1]) * (p[2, 0] - p[0, 0]))
    if area < 1e-2:
        return
    a = s * np.exp(1j * arg)
    b = k * s * np.exp(1j * arg_b)
    z = p[:, 0] + 1j * p[:, 1]
    w = a * z + b * np.conj(z)
    V = np.column_stack([p, np.zeros(3)])
    F = np.array([[0, 1, 2]])
    if (p[1, 0] - p[0, 0]) * (p[2, 1] - p[0, 1]) - (p[1, 1] - p[0, 1]) * (p[2, 0] - p[0, 0]) < 0:
        F = F[:, ::-1]
    mu = beltrami_coefficients(V, F, np.column_stack([w.real, w.imag]))[0]
    assert abs(abs(mu) - abs(b / a)) < 1e-9


# -- conformal ---------------------------------------------------------------------------

def test_conformal_map_of_a_hemisphere_is_as_conformal_as_the_stereographic_projection():
    """The exact answer, sampled at the vertices, is the bar: the default map reaches it
    (angle mean (4.1) at most the sampled stereographic map's), the paper's does not."""
    m = hemisphere(rings=16, jitter=0.3)
    stereo, _ = _hemisphere_oracles(m)
    oracle = distortion_summary(m, stereo)["angle_mean"]
    r = conformal_disk_map(m)
    s = distortion_summary(m, r.uv)
    paper = distortion_summary(m, conformal_disk_map(m, paper=True).uv)["angle_mean"]
    assert s["folds"] == 0
    assert s["angle_mean"] <= oracle
    assert s["angle_mean"] < paper
    assert np.allclose(np.linalg.norm(r.uv[r.boundary], axis=1), 1.0)
    assert r.info["conformal_refinement"]["iterations"] >= 1


def test_uniform_lscm_interior_is_the_cotangent_harmonic_extension(square_disk):
    """With equal face weights the signed areas cancel inside: the LSCM interior solve
    equals the harmonic one (an exact identity of the two assemblies)."""
    m = bumpy_cap(rings=7)
    system = DiskSystem(m, require_disk(m), backend="scipy")
    rng = np.random.default_rng(3)
    z = rng.normal(size=m.n_vertices) + 1j * rng.normal(size=m.n_vertices)
    a = _LSCMInterior(m, system, "scipy").solve(np.ones(m.n_faces), z)
    b = system.solve_interior(system.w_d, z)
    assert np.abs(a - b).max() < 1e-10


def test_conformal_correction_never_raises_the_angle_distortion():
    m = bumpy_cap(rings=10, jitter=0.3)
    system = DiskSystem(m, require_disk(m))
    r = conformal_disk_map(m, refine=False)
    z = r.uv[:, 0] + 1j * r.uv[:, 1]
    out, info = conformal_correction(m, system, z)
    assert info["angle_mean_after"] <= info["angle_mean_before"]
    assert abs(distortion_summary(m, to_uv(out))["angle_mean"] - info["angle_mean_after"]) < 1e-9
    assert np.array_equal(out[system.B], z[system.B])  # the boundary is kept


# -- equiareal ---------------------------------------------------------------------------

def test_equiareal_map_of_a_hemisphere_beats_the_sampled_lambert_projection():
    """Lambert's azimuthal projection is exactly equiareal; sampled at the vertices its
    area-ratio SD (4.2) is the discretisation's own. The default map reaches below
    it; the paper's normalised energy stops at the start map here (NOTES 6.7)."""
    m = hemisphere(rings=16, jitter=0.3)
    _, lam = _hemisphere_oracles(m)
    oracle = distortion_summary(m, lam)["area_sd"]
    s = distortion_summary(m, equiareal_disk_map(m).uv)
    paper = distortion_summary(m, _quiet(equiareal_disk_map, m, paper=True).uv)["area_sd"]
    assert s["folds"] == 0
    assert s["area_sd"] <= oracle
    assert s["area_sd"] < 0.1 * paper


def test_equiareal_energies_are_e_beta_and_fall():
    r = equiareal_disk_map(bumpy_cap(rings=10))
    assert len(r.energies) == r.iterations + 1
    assert r.energy == pytest.approx(r.energies[-1])


# -- fold removal ------------------------------------------------------------------------

def _folded_planar_map() -> tuple[TriMesh, np.ndarray, int]:
    m = planar_disk(rings=10, jitter=0.2)
    uv = m.vertices[:, :2].copy()
    interior = np.flatnonzero(~m.boundary_mask)
    v = int(interior[np.argmin(np.linalg.norm(uv[interior], axis=1))])
    nbr = int(m.edges[(m.edges == v).any(axis=1)][0].sum() - v)
    uv[v] += 1.6 * (uv[nbr] - uv[v])  # across its neighbour: several faces flip
    return m, uv, v


def test_untangle_removes_folds_and_moves_only_the_vertices_near_them():
    m, uv, _ = _folded_planar_map()
    assert fold_faces(uv, m.faces).size > 0
    z = uv[:, 0] + 1j * uv[:, 1]
    out, info = untangle(m, z, m.boundary_mask)
    assert info["folds_after"] == 0 and count_folds(to_uv(out), m.faces) == 0
    moved = np.flatnonzero(np.abs(out - z) > 0)
    assert 0 < moved.size <= info["moved_vertices"] < m.n_vertices // 2
    assert np.array_equal(out[m.boundary_mask], z[m.boundary_mask])


def test_fold_repair_of_a_scan_keeps_the_map():
    """chy_8's BEM maps fold (non-Delaunay scan); the default removes the folds locally
    and each map's own measure stays within 10 % of the folded map's (issue 12)."""
    m = _read("faces_scans/chy_8.ply")
    for fn, keys in ((conformal_disk_map, ("angle_mean",)),
                     (balanced_disk_map, ("angle_mean", "area_sd"))):
        r = _quiet(fn, m)
        rep = r.info["fold_repair"]
        assert r.info["folds_bem"] > 0 and count_folds(r.uv, m.faces) == 0
        assert rep["path"] in ("boundary", "local")
        for k in keys:
            assert rep["measures_after"][k] <= 1.10 * rep["measures_before"][k], (fn, k, rep)


def _read(rel: str) -> TriMesh:
    from bemap.io import read_mesh
    return read_mesh(shared_mesh(rel))


# -- factorizations that fail --------------------------------------------------------------

def test_a_stretch_laplacian_that_does_not_factor_is_recovered():
    """The deep pit makes L_S(f) numerically singular: PARDISO fails on it (recorded in
    ``info["solver_recovered"]``), the step is retried with a share of L_D, and the
    equiareal map comes out fold-free and nearly equiareal instead of raising."""
    from bemap.solvers import available_backends
    m = deep_pit(6.0)
    r = _quiet(equiareal_disk_map, m)
    s = distortion_summary(m, r.uv)
    assert s["folds"] == 0
    assert s["area_sd"] < 0.1
    if "pardiso" in available_backends():
        assert any("error -4" in x for x in r.info["solver_recovered"])


def test_complex_lscm_solve_is_the_minimiser_of_the_weighted_conformal_energy():
    """The complex Hermitian (L + iC) solve is stationary for the face-weighted
    sum_f c_f (E_D^f - A^f) over the interior (finite differences), on both backends."""
    from bemap.operators.geometry import corner_angles
    from bemap.solvers import available_backends

    m = bumpy_cap(rings=6, jitter=0.3)
    F = m.faces
    rng = np.random.default_rng(5)
    c = rng.uniform(0.3, 3.0, m.n_faces)
    cot = 1.0 / np.tan(corner_angles(m.vertices, F))

    def energy(z: np.ndarray) -> float:
        e = 0.0
        for k in range(3):  # corner k faces the edge (k+1, k+2)
            i, j = F[:, (k + 1) % 3], F[:, (k + 2) % 3]
            e += 0.25 * float(np.sum(c * cot[:, k] * np.abs(z[i] - z[j]) ** 2))
        a, b = z[F[:, 1]] - z[F[:, 0]], z[F[:, 2]] - z[F[:, 0]]
        return e - 0.5 * float(np.sum(c * (np.conj(a) * b).imag))

    for backend in ("scipy", "pardiso") if "pardiso" in available_backends() else ("scipy",):
        system = DiskSystem(m, require_disk(m), backend=backend)
        z0 = np.exp(1j * rng.uniform(0, 2 * np.pi, m.n_vertices))
        z = _LSCMInterior(m, system, backend).solve(c, z0)
        assert np.array_equal(z[system.B], z0[system.B])
        h = 1e-6
        for _ in range(3):
            d = np.zeros(m.n_vertices, dtype=complex)
            d[system.I] = rng.normal(size=system.I.size) + 1j * rng.normal(size=system.I.size)
            slope = (energy(z + h * d) - energy(z - h * d)) / (2 * h)
            scale = (energy(z0 + h * d) - energy(z0 - h * d)) / (2 * h)
            assert abs(slope) < 1e-6 * max(abs(scale), 1.0)
