"""The L-BFGS stage of the default equiareal map: its gradient, and what it buys."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from bemap.mesh import require_disk
from bemap.metrics import distortion_summary
from bemap.parameterization import equiareal_disk_map
from bemap.parameterization._engine import initial_map
from bemap.parameterization._stretch import _Stretch, minimise_stretch
from bemap.parameterization._system import DiskSystem
from bemap.shapes import bumpy_cap, hemisphere


def _quiet(func, *args, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return func(*args, **kw)


def test_the_scale_free_stretch_gradient_matches_finite_differences():
    mesh = bumpy_cap(rings=6)
    s = DiskSystem(mesh, require_disk(mesh))
    z = initial_map(mesh, s, mass_centre="vertex", boundary_init="arclength")
    fun = _Stretch(s, 0.5 * float(mesh.double_areas.sum()))
    rng = np.random.default_rng(2)
    x = fun.pack(z) + 1e-3 * rng.normal(size=fun.pack(z).size)
    _, g, _ = fun(x)
    for _ in range(3):
        d = rng.normal(size=x.size)
        h = 1e-6
        fd = (fun(x + h * d)[0] - fun(x - h * d)[0]) / (2 * h)
        assert float(np.dot(g, d)) == pytest.approx(fd, rel=1e-5)


def test_lbfgs_lowers_the_stretch_energy_and_keeps_the_boundary_on_the_circle():
    mesh = bumpy_cap(rings=10)
    s = DiskSystem(mesh, require_disk(mesh))
    z = initial_map(mesh, s, mass_centre="vertex", boundary_init="arclength")
    area = 0.5 * float(mesh.double_areas.sum())
    ws = s.stretch_weights(z)
    out, info = minimise_stretch(s, z, ws, area, max_iter=20, rtol=0.0)
    assert info["excess_after"] < 0.2 * info["excess_before"]
    assert np.all(np.diff(info["energies"]) <= 0)  # Armijo: every step lowers R
    assert np.allclose(np.abs(out[s.B]), 1.0)


@pytest.mark.parametrize("mesh", [bumpy_cap(rings=12), hemisphere(12)],
                         ids=["bumpy_cap", "hemisphere"])
def test_the_lbfgs_stage_beats_the_fixed_point_iteration_alone(mesh):
    """The earlier default (60 fixed-point steps, stretch_iter=0) against the new one."""
    fixed = _quiet(equiareal_disk_map, mesh, max_iter=60, stretch_iter=0)
    new = _quiet(equiareal_disk_map, mesh)
    a_fixed = distortion_summary(mesh, fixed.uv)["area_sd"]
    a_new = distortion_summary(mesh, new.uv)["area_sd"]
    assert a_new < a_fixed
    assert distortion_summary(mesh, new.uv)["folds"] == 0
    info = new.info["stretch_refinement"]
    assert info["iterations"] >= 1 and not info["fallback"]
    assert len(new.energies) == new.iterations + 1 and new.energy == pytest.approx(new.energies[-1])


def test_paper_mode_has_no_lbfgs_stage():
    r = _quiet(equiareal_disk_map, bumpy_cap(rings=6), paper=True)
    assert "stretch_refinement" not in r.info


@pytest.mark.parametrize("bad", [-1, True, 1.5])
def test_stretch_iter_must_be_a_non_negative_integer(bad):
    with pytest.raises(ValueError, match="stretch_iter"):
        equiareal_disk_map(bumpy_cap(rings=4), stretch_iter=bad)


def test_an_lbfgs_stage_that_folds_is_discarded(monkeypatch):
    """When the L-BFGS stage leaves a fold, the fixed-point iteration goes on instead, and
    the map is the one the fixed-point iteration alone gives."""
    import bemap.parameterization._stretch as stretch

    def folding(system, z, w, area, **kw):
        out = z.copy()
        i = system.I[0]
        out[i] = -out[i] * 3.0  # far across the disk: its faces flip
        return out, {"iterations": 1, "evaluations": 1, "excess_before": 0.0,
                     "excess_after": 0.0, "stop": "max_iter", "energies": [1.0], "e_beta": []}

    monkeypatch.setattr(stretch, "minimise_stretch", folding)
    monkeypatch.setattr(stretch, "POLISH_ITER", 0)  # the polish would unfold one vertex
    mesh = bumpy_cap(rings=8)
    r = _quiet(equiareal_disk_map, mesh)
    info = r.info["stretch_refinement"]
    assert info["fallback"] and info["folds_after"] > 0
    fixed = _quiet(equiareal_disk_map, mesh, max_iter=60, stretch_iter=0)
    assert np.abs(r.uv - fixed.uv).max() < 1e-12
