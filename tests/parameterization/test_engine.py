"""The g(beta) engine: every evaluation iterates, option checks, the gradient of E_beta."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from bemap.mesh import TriMesh, require_disk
from bemap.mesh.repair import remove_unreferenced
from bemap.mesh.topology import boundary_loops
from bemap.parameterization import balanced_disk_map, conformal_disk_map, equiareal_disk_map
from bemap.parameterization._engine import STOPS, Engine, initial_map
from bemap.parameterization._system import DiskSystem
from bemap.shapes import bumpy_cap, hemisphere


def fan_filled(rings: int = 12, centres=((0.35, 0.0), (-0.35, 0.1)),
               radius: float = 0.16) -> TriMesh:
    """A hemisphere with two holes cut and each closed by a fan around its centroid
    (how a quick hole filler closes a scan's eyes or mouth)."""
    m = hemisphere(rings)
    V, F = np.array(m.vertices), np.array(m.faces)
    c = V[F].mean(axis=1)
    keep = np.ones(len(F), dtype=bool)
    for cx, cy in centres:
        keep &= np.hypot(c[:, 0] - cx, c[:, 1] - cy) > radius
    holed = remove_unreferenced(TriMesh(V, F[keep])).mesh
    V = np.array(holed.vertices)
    loops = sorted(boundary_loops(holed), key=len)
    assert len(loops) == 1 + len(centres)
    faces = [holed.faces]
    for lp in loops[:-1]:
        k = len(V)
        V = np.vstack([V, V[lp].mean(axis=0)])
        faces.append(np.column_stack([lp[::-1], np.roll(lp[::-1], -1), np.full(len(lp), k)]))
    return TriMesh(V, np.vstack(faces))


def _quiet(func, *args, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return func(*args, **kw)


def test_fan_filled_mesh_defeats_the_published_rule():
    # the defect: the paper's stop-on-increase returns the start map at every beta
    mesh = fan_filled()
    require_disk(mesh)
    for beta in (0.1, 0.5, 0.9):
        r = balanced_disk_map(mesh, beta=beta, paper=True)
        assert r.iterations == 0 and r.info["stop"] == "increase"


def test_every_evaluation_iterates_on_a_fan_filled_mesh():
    mesh = fan_filled()
    r = _quiet(balanced_disk_map, mesh)
    assert len(r.evaluations) >= 3
    for ev in r.evaluations:
        assert ev.iterations >= 1, ev
        assert ev.stop in STOPS and ev.stop != "stationary"
        assert ev.energies[-1] < ev.energies[0]  # each accepted step lowered E_beta
    maps = {b: _quiet(balanced_disk_map, mesh, beta=b).uv for b in (0.2, 0.5, 0.9)}
    assert np.abs(maps[0.2] - maps[0.5]).max() > 1e-3
    assert np.abs(maps[0.5] - maps[0.9]).max() > 1e-3
    assert np.abs(maps[0.2] - maps[0.9]).max() > 1e-3


def test_a_stationary_start_map_is_reported_as_such():
    # a planar disk's initial map is exactly harmonic and circular: at beta = 0 nothing
    # lowers E_0 along the interior, so the start map may come back, and says why
    from bemap.shapes import planar_disk

    r = balanced_disk_map(planar_disk(rings=6), beta=0.0)
    if r.iterations == 0:
        assert r.info["stop"] == "stationary" and "stationary" in r.info["note_start_map"]


@pytest.mark.parametrize("beta", [0.0, 0.3, 1.0])
def test_energy_gradient_matches_finite_differences(beta):
    mesh = bumpy_cap(rings=6)
    s = DiskSystem(mesh, require_disk(mesh))
    f0 = initial_map(mesh, s, mass_centre="vertex", boundary_init="dipole")
    rng = np.random.default_rng(3)
    f = f0 + 0.01 * (rng.normal(size=f0.size) + 1j * rng.normal(size=f0.size))
    eng = Engine(s, f0, max_iter=1)
    g = 2.0 * s.apply(s.energy_gradient_weights(beta, f), f)
    d = rng.normal(size=f.size) + 1j * rng.normal(size=f.size)
    h = 1e-6
    fd = (eng.weights(beta, f + h * d)[1] - eng.weights(beta, f - h * d)[1]) / (2 * h)
    assert np.real(np.vdot(g, d)) == pytest.approx(fd, rel=1e-6)


@pytest.mark.parametrize("bad", [0, -1, True, 2.5, "3"])
def test_max_iter_must_be_a_positive_integer(bad):
    mesh = bumpy_cap(rings=4)
    for fn in (balanced_disk_map, conformal_disk_map, equiareal_disk_map):
        with pytest.raises(ValueError, match="max_iter must be an integer >= 1"):
            fn(mesh, max_iter=bad)


@pytest.mark.parametrize("bad", [True, False, "0.3", float("nan"), -0.1, 1.5, None])
def test_beta_must_be_a_real_number_in_the_unit_interval(bad):
    with pytest.raises(ValueError, match="beta must be"):
        balanced_disk_map(bumpy_cap(rings=4), beta=bad)


def test_integer_and_numpy_betas_are_accepted():
    mesh = bumpy_cap(rings=4)
    assert balanced_disk_map(mesh, beta=np.float32(0.25)).beta == pytest.approx(0.25)
    assert balanced_disk_map(mesh, beta=1).beta == 1.0
