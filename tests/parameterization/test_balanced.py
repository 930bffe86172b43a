"""Analytic oracles and invariances of the BEM disk maps."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bemap.errors import FoldoverWarning, MultipleBoundariesError, NotADiskError
from bemap.mesh import TriMesh, require_disk
from bemap.metrics import distortion_summary
from bemap.operators import count_folds, signed_areas
from bemap.parameterization import (
    METHODS,
    BetaAtBoundWarning,
    balanced_disk_map,
    conformal_disk_map,
    equiareal_disk_map,
    parameterize_disk,
)
from bemap.parameterization._folds import monotone_boundary as _monotone_boundary
from bemap.parameterization._system import DiskSystem
from bemap.parameterization.kernels import initial_disk_map
from bemap.shapes import bumpy_cap, planar_disk, rough_disk
from tests.strategies import disk_meshes, similarity_transforms


def _quiet(func, *args, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return func(*args, **kw)


def _align(za: np.ndarray, zb: np.ndarray) -> float:
    """Max distance between two complex maps after the best rotation of the first."""
    rot = np.vdot(za, zb)
    rot /= abs(rot)
    return float(np.abs(zb - rot * za).max())


def _z(uv):
    return uv[:, 0] + 1j * uv[:, 1]


def test_planar_disk_conformal_map_has_near_zero_angle_distortion():
    mesh = planar_disk(10, jitter=0.2)
    result = conformal_disk_map(mesh)
    s = distortion_summary(mesh, result.uv)
    assert s["angle_mean"] < 0.2  # degrees; a bumpy cap is > 2
    assert s["folds"] == 0


@pytest.mark.parametrize("method", sorted(METHODS))
def test_boundary_lies_on_the_unit_circle(disk_mesh, method):
    result = _quiet(parameterize_disk, disk_mesh, method)
    r = np.linalg.norm(result.uv[result.boundary], axis=1)
    assert np.allclose(r, 1.0, atol=1e-12)
    assert np.linalg.norm(result.uv, axis=1).max() <= 1.0 + 1e-12
    assert np.array_equal(result.boundary, require_disk(disk_mesh))


@settings(max_examples=20, deadline=None)
@given(mesh=disk_meshes())
def test_initial_map_is_fold_free_on_planar_delaunay_meshes(mesh):
    flat = TriMesh(np.column_stack([mesh.vertices[:, :2], np.zeros(mesh.n_vertices)]),
                   mesh.faces)
    system = DiskSystem(flat, require_disk(flat))
    uv = initial_disk_map(flat, system)
    assert (signed_areas(uv, flat.faces) > 0).all()


def test_balanced_lies_between_conformal_and_equiareal():
    mesh = bumpy_cap(12)
    maps = {name: _quiet(METHODS[name], mesh) for name in ("conformal", "balanced", "equiareal")}
    s = {k: distortion_summary(mesh, v.uv) for k, v in maps.items()}
    assert 0.0 < maps["balanced"].beta < 1.0
    assert s["conformal"]["angle_mean"] < s["balanced"]["angle_mean"] < s["equiareal"]["angle_mean"]
    assert s["equiareal"]["area_sd"] < s["balanced"]["area_sd"] < s["conformal"]["area_sd"]
    b = maps["balanced"]
    assert b.energy == pytest.approx(max(e.energy for e in b.evaluations))
    assert len(b.energies) == b.iterations + 1
    assert all(np.diff(b.energies) <= 0)  # the stop rule keeps only decreasing steps


# The invariances are tested at a fixed beta: with beta* searched, round-off can move
# fminbnd's last step by up to its tolerance, which is not a property of the map.
@settings(max_examples=5, deadline=None)
@given(mesh=disk_meshes(min_rings=3, max_rings=5), transform=similarity_transforms())
def test_invariant_under_similarity_of_the_input(mesh, transform):
    s, R, t = transform
    moved = TriMesh(s * mesh.vertices @ R.T + t, mesh.faces)
    a = _quiet(balanced_disk_map, mesh, beta=0.35)
    b = _quiet(balanced_disk_map, moved, beta=0.35)
    assert _align(_z(a.uv), _z(b.uv)) < 1e-6
    sa, sb = _quiet(balanced_disk_map, mesh), _quiet(balanced_disk_map, moved)
    assert abs(sa.beta - sb.beta) < 0.02


@settings(max_examples=5, deadline=None)
@given(mesh=disk_meshes(min_rings=3, max_rings=5))
def test_vertex_permutation_permutes_the_map(mesh):
    perm = np.random.default_rng(mesh.n_vertices).permutation(mesh.n_vertices)
    inverse = np.argsort(perm)
    shuffled = TriMesh(mesh.vertices[perm], inverse[mesh.faces])
    a = _quiet(balanced_disk_map, mesh, beta=0.35)
    b = _quiet(balanced_disk_map, shuffled, beta=0.35)
    assert _align(_z(a.uv)[perm], _z(b.uv)) < 1e-6


@settings(max_examples=5, deadline=None)
@given(mesh=disk_meshes(min_rings=3, max_rings=5))
def test_rotating_face_index_order_rotates_the_map(mesh):
    F = np.roll(mesh.faces, 1, axis=1)
    a = _quiet(balanced_disk_map, mesh, beta=0.35)
    b = _quiet(balanced_disk_map, TriMesh(mesh.vertices, F), beta=0.35)
    assert _align(_z(a.uv), _z(b.uv)) < 1e-6


def test_nearly_developable_mesh_is_reported():
    # a flat disk: both energies are already controlled by one map, g is monotone
    with pytest.warns(BetaAtBoundWarning, match="at a bound"):
        result = balanced_disk_map(planar_disk(rings=8))
    assert result.info["beta_at_bound"]
    assert "--beta" in result.info["note"]
    # at the conformal end the map is the conformal map itself, refinements and all (the
    # BEM iterate at beta* = 1e-4 lacked them), with the search's evaluations kept
    from bemap.parameterization import conformal_disk_map

    conformal = conformal_disk_map(planar_disk(rings=8))
    assert result.method == "balanced" and result.info["end_map"] == "conformal"
    assert np.array_equal(result.uv, conformal.uv) and result.beta == 0.0
    assert len(result.evaluations) > 0 and result.seconds["search"] > 0


def test_fixed_beta_and_bad_beta():
    mesh = bumpy_cap(6)
    r = balanced_disk_map(mesh, beta=0.3)
    assert r.beta == 0.3 and r.evaluations == ()
    with pytest.raises(ValueError, match="beta must be in"):
        balanced_disk_map(mesh, beta=1.5)
    with pytest.raises(ValueError, match="unknown method"):
        parameterize_disk(mesh, "tutte")


def test_equiareal_beats_conformal_on_area():
    mesh = bumpy_cap(10)
    c = distortion_summary(mesh, conformal_disk_map(mesh).uv)
    e = distortion_summary(mesh, _quiet(equiareal_disk_map, mesh).uv)
    assert e["area_sd"] < 0.5 * c["area_sd"]


def test_refuses_non_disks(annulus, tetrahedron):
    with pytest.raises(MultipleBoundariesError):
        balanced_disk_map(annulus)
    with pytest.raises(NotADiskError):
        conformal_disk_map(tetrahedron)


def test_paper_mode_folds_on_a_scan_like_mesh_and_the_default_does_not():
    mesh = rough_disk(8, rng=1)
    with pytest.warns(FoldoverWarning, match="folded faces"):
        paper = balanced_disk_map(mesh, paper=True)
    assert count_folds(paper.uv, mesh.faces) > 0
    default = _quiet(balanced_disk_map, mesh)
    assert count_folds(default.uv, mesh.faces) == 0
    assert abs(default.beta - paper.beta) < 0.02  # the published search, looser tolerances
    assert default.info["fold_repair"]["folds_before"] > 0


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 10_000), roughness=st.floats(0.1, 0.35),
       method=st.sampled_from(sorted(METHODS)))
def test_default_maps_are_fold_free_on_rough_meshes(seed, roughness, method):
    """Tutte-Floater: clamped positive weights on an ordered circular boundary cannot fold."""
    mesh = rough_disk(7, roughness=roughness, rng=seed)
    result = _quiet(parameterize_disk, mesh, method)
    assert count_folds(result.uv, mesh.faces) == 0
    assert np.allclose(np.linalg.norm(result.uv[result.boundary], axis=1), 1.0)


def test_monotone_boundary_fixes_back_steps():
    mesh = planar_disk(6)
    B = require_disk(mesh)
    t = 2 * np.pi * np.arange(B.size) / B.size
    t[[5, 6]] = t[[6, 5]]  # a back-step
    t[20] = t[17]
    out, moved = _monotone_boundary(mesh, B, np.exp(1j * t))
    theta = np.unwrap(np.angle(out))
    assert moved >= 2
    assert (np.diff(theta) > 0).all() and theta[-1] - theta[0] < 2 * np.pi
    t0 = 2 * np.pi * np.arange(B.size) / B.size
    _, none_moved = _monotone_boundary(mesh, B, np.exp(1j * t0))
    assert none_moved == 0
