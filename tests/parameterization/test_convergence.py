"""info["convergence"]: which stage made the map, whether it stopped at its own tolerance, why."""

from __future__ import annotations

import warnings

import bemap
from bemap.shapes import bumpy_cap, starfish


def _maps(mesh, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return {f.__name__: f(mesh, **kw) for f in (bemap.conformal_disk_map,
                                                    bemap.balanced_disk_map,
                                                    bemap.equiareal_disk_map)}


def test_every_map_says_which_stage_stopped_and_why():
    for name, r in _maps(bumpy_cap(8)).items():
        c = r.info["convergence"]
        assert set(c) == {"stage", "converged", "stop", "normal", "why"}, name
        assert c["normal"] == (c["stop"] != "solver"), name
        assert isinstance(c["converged"], bool) and c["why"]
    stages = {n: r.info["convergence"]["stage"] for n, r in _maps(bumpy_cap(8)).items()}
    assert stages == {"conformal_disk_map": "conformal_boundary",
                      "balanced_disk_map": "fixed_point",
                      "equiareal_disk_map": "stretch_lbfgs"}


def test_an_iteration_limit_is_not_called_converged():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = bemap.balanced_disk_map(bumpy_cap(8), beta=0.5, max_iter=1)
    c = r.info["convergence"]
    assert r.bem.iterations == 1 and c["stop"] == "max_iter" and not c["converged"]
    assert "the iteration limit" in c["why"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = bemap.equiareal_disk_map(bumpy_cap(8), stretch_iter=1)
    c = r.info["convergence"]
    assert c["stage"] == "stretch_lbfgs" and not c["converged"]


def test_a_paper_map_reports_the_published_stop():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = bemap.conformal_disk_map(bumpy_cap(8), paper=True)
    c = r.info["convergence"]
    assert c["stage"] == "fixed_point" and c["stop"] == r.info["stop"]


def test_the_last_stage_of_a_crowded_map_reports_its_own_stop():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = bemap.conformal_disk_map(starfish(4, 1.5, 0.15, spacing=0.04))
    cr = r.info["conformal_refinement"]
    assert cr["start"] == "boundary_first"  # its arms fold otherwise
    # the boundary-first map's arms are crowded, so the MIPS descent finishes them last
    mi = cr["crowded_mips"]
    assert mi["kept"] and mi["angle_mean_after"] < mi["angle_mean_before"]
    c = r.info["convergence"]
    assert c["stage"] == "mips" and "crowded" in c["why"]
    assert c["stop"] == mi["stop"] and c["converged"] == (mi["stop"] in ("converged",
                                                                           "stationary"))
