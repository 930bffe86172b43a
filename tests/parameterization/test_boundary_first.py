"""The boundary-first conformal map (log scale factors) and where the default conformal map
uses it: shapes whose limbs map to exponentially small arcs."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import bemap
from bemap.mesh import require_disk
from bemap.parameterization._refine import boundary_first_disk
from bemap.parameterization._system import DiskSystem, to_uv
from bemap.shapes import finger, finger_conformal_uv, planar_disk, starfish, tree


def _bff(mesh):
    system = DiskSystem(mesh, require_disk(mesh))
    return boundary_first_disk(mesh, system)


def test_the_unit_disk_maps_to_itself():
    m = planar_disk(rings=10, jitter=0.3)
    z, info = _bff(m)
    # its boundary already turns like a circle at its own lengths: u = 0, the map is the
    # harmonic extension of the rim as it is, i.e. the identity on a planar mesh
    assert info["log_scale_range"] < 1e-9
    assert np.abs(to_uv(z) - m.vertices[:, :2]).max() < 1e-9


def test_on_a_long_finger_it_reaches_the_exact_maps_floor():
    m = finger(4.0, 0.1, segments=32)
    z, info = _bff(m)
    s = bemap.distortion_summary(m, to_uv(z))
    exact = bemap.distortion_summary(m, finger_conformal_uv(m.vertices, 4.0, 0.1))
    assert s["folds"] == 0
    assert s["angle_mean"] < 1.02 * exact["angle_mean"]
    # the tip's image is exp(-40) small; the scale factors say so without underflow
    assert info["log_scale_range"] < 1e-6  # the rim of a finger is a round circle already
    r_tip = np.abs(z).min()
    assert 0 < r_tip < 1e-10


def test_the_default_conformal_map_of_a_starfish_is_fold_free_and_beats_choi_lui():
    # five arms, tips about exp(-pi L / 2r) = 1e-9 of the disk: the energy steps stall and
    # fold the arms (775 faces before the repair, angle mean 15.6 after it, until 2026-12-19)
    m = starfish()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = bemap.conformal_disk_map(m)
    s = bemap.distortion_summary(m, r.uv)
    cr = r.info["conformal_refinement"]
    assert cr["start"] == "boundary_first" and cr["bem"]["folds"] > 0
    assert s["folds"] == 0
    # Choi and Lui's disk_conformal_map on this mesh (GNU Octave 7.3, bench/peers.py,
    # 2026-12-19): angle mean 4.279 with 1 folded face
    assert s["angle_mean"] < 4.279
    assert cr["boundary_first"]["log_scale_range"] > 15


def test_a_map_the_energy_steps_make_fold_free_never_tries_it():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = bemap.conformal_disk_map(finger(2.0, 0.2, segments=24))
    assert r.info["conformal_refinement"]["start"] == "bem"
    assert "boundary_first" not in r.info["conformal_refinement"]


@pytest.fixture(scope="module")
def tree_equiareal():
    """The branching tree and its default equiareal map (made once for the tests below)."""
    m = tree(3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return m, bemap.equiareal_disk_map(m)


def test_the_equiareal_map_of_a_tree_beats_sem_fold_free(tree_equiareal):
    # the fixed-point steps fold the twigs (45 faces); L-BFGS then takes no step that adds a
    # fold, and its map (lower stretch energy than the fixed-point fallback's) is kept
    m, r = tree_equiareal
    s = bemap.distortion_summary(m, r.uv)
    sr = r.info["stretch_refinement"]
    assert sr["folds_before"] > 0 and not sr["fallback"]
    assert sr["folds_after"] <= sr["folds_before"]
    assert s["folds"] == 0
    # DiskmapSEM on this mesh (GNU Octave 7.3, bench/peers.py, 2026-12-19): area SD 0.4970
    # with 48 folded faces; bemap's was 0.4085 before the fold-aware line search
    assert s["area_sd"] < 0.2


def test_a_limb_below_double_precision_gets_a_fold_free_map_and_says_so():
    # three arms whose tips a conformal map shrinks to exp(-47) of the disk: no conformal map
    # of it is representable (the published one folds 630 faces; the repaired one 254)
    m = starfish(3, 3.0, 0.1, spacing=0.05)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = bemap.conformal_disk_map(m)
    cr = r.info["conformal_refinement"]
    assert cr["start"] == "boundary_first_floored"
    assert cr["scale_floor"]["folded_map"]["folds"] > 0
    assert bemap.distortion_summary(m, r.uv)["folds"] == 0 and r.info["folds"] == 0
    # the floor is the largest of SCALE_FLOORS that is fold-free: the next larger one folds
    from bemap.parameterization._finish import SCALE_FLOORS
    floor = cr["scale_floor"]["floor"]
    bigger = [f for f in SCALE_FLOORS if f > floor]
    system = DiskSystem(m, require_disk(m))
    for f in bigger:
        z, _ = boundary_first_disk(m, system, floor=f)
        assert bemap.distortion_summary(m, to_uv(z))["folds"] > 0
    assert "double precision" in r.info["convergence"]["why"]
    # the floored map's squeezed limbs are opened by the MIPS descent, which never folds:
    # angle mean 21.0 -> 14.9 here; the map returned is its best iterate
    mi = cr["mips"]
    assert r.info["convergence"]["stage"] == "mips"
    assert mi["iterations"] > 0 and mi["energy_after"] < mi["energy_before"]
    assert mi["angle_mean_after"] < 0.8 * mi["angle_mean_before"]
    assert abs(bemap.distortion_summary(m, r.uv)["angle_mean"] - mi["angle_mean_after"]) < 1e-9


def test_the_floor_holds_the_boundary_scale_factors():
    m = starfish()
    system = DiskSystem(m, require_disk(m))
    _, free = boundary_first_disk(m, system)
    _, held = boundary_first_disk(m, system, floor=10.0)
    assert free["log_scale_range"] > 15 and held["log_scale_range"] <= 10.0 + 1e-12


def test_a_long_tubes_equiareal_map_is_also_run_from_its_start():
    # the harmonic start shrinks the tube's end to exp(-40): the finish stalls far from
    # equiareal (area SD 0.4589 here until 2026-12-19); L-BFGS from the start, taking no step
    # that folds, gets further, and its map is kept for its lower area SD
    m = finger(4.0, 0.1, segments=24)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = bemap.equiareal_disk_map(m)
    fs = r.info["stretch_refinement"]["from_start"]
    s = bemap.distortion_summary(m, r.uv)
    assert fs["kept"] and fs["area_sd"] < fs["repaired_area_sd"]
    assert s["folds"] == 0 and abs(s["area_sd"] - fs["area_sd"]) < 1e-12
    assert s["area_sd"] < 0.4589
    assert "from the start map" in r.info["convergence"]["why"]


def test_an_ordinary_equiareal_map_never_runs_from_its_start():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = bemap.equiareal_disk_map(finger(1.0, 0.2, segments=24))
    assert "from_start" not in r.info["stretch_refinement"]


def test_a_balanced_map_that_folds_beyond_repair_is_run_from_the_arclength_start():
    # the dipole start shrinks the tips to exp(-47): the map at beta* folds 169 faces that the
    # repair cannot unfold; the iteration from the arc-length start at the same beta can be
    m = starfish(3, 3.0, 0.1, spacing=0.05)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = bemap.balanced_disk_map(m)
        p = bemap.balanced_disk_map(m, paper=True)
    af = r.info["arclength_fallback"]
    assert af["kept"] and af["folded_map"]["folds"] > 0
    assert bemap.distortion_summary(m, r.uv)["folds"] == 0 and r.info["folds"] == 0
    assert bemap.distortion_summary(m, p.uv)["folds"] > 0   # the published map folds
    assert "arc-length start" in r.info["convergence"]["why"]
    # beta* is the search's, not searched again
    assert r.beta == r.bem.beta and 0 < r.beta < 1


def test_a_fold_free_balanced_map_never_falls_back():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = bemap.balanced_disk_map(finger(1.0, 0.2, segments=24))
    assert "arclength_fallback" not in r.info


def test_the_mips_descent_never_folds_and_lowers_the_angle_distortion():
    # a fold-free but strongly distorted start: the harmonic map of a bumpy cap with its
    # boundary on the circle, then squeezed towards one side (a Moebius-like crowding)
    from bemap.parameterization._newton import minimise_mips
    from bemap.shapes import bumpy_cap

    m = bumpy_cap(rings=10)
    system = DiskSystem(m, require_disk(m))
    r = bemap.conformal_disk_map(m)
    z = r.uv[:, 0] + 1j * r.uv[:, 1]
    w = z * np.abs(z) ** 3          # radial squeeze: injective, far from conformal
    before = bemap.distortion_summary(m, to_uv(w))
    assert before["folds"] == 0
    out, info = minimise_mips(m, w, system.is_b, max_iter=30)
    after = bemap.distortion_summary(m, to_uv(out))
    assert after["folds"] == 0
    assert np.array_equal(out[system.B], w[system.B])        # the fixed vertices stay
    assert after["angle_mean"] < 0.5 * before["angle_mean"]
    assert info["angle_mean_after"] == pytest.approx(after["angle_mean"], abs=1e-9)


def test_a_crowded_conformal_map_is_finished_on_its_crowded_faces():
    # a tube of L/r 20: the conformal map shrinks it to 1e-18 of its area share, and the
    # L1-reweighted correction keeps none of its solves there; the MIPS descent on the
    # crowded faces lowers the angle mean (6.217 -> 6.121) without folding a face
    m = finger(2.0, 0.1, segments=24)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = bemap.conformal_disk_map(m)
    cr = r.info["conformal_refinement"]
    assert cr["iterations"] < 4
    mi = cr["crowded_mips"]
    assert mi["kept"] and 0 < mi["moved_vertices"] < m.n_vertices
    s = bemap.distortion_summary(m, r.uv)
    assert s["folds"] == 0
    assert s["angle_mean"] == pytest.approx(mi["angle_mean_after"], abs=1e-9)
    assert mi["angle_mean_after"] < mi["angle_mean_before"] - 0.05


def test_a_mesh_the_correction_handles_is_not_polished():
    # a smooth cap: the correction keeps all its solves, nothing is crowded or moved
    from bemap.shapes import bumpy_cap

    r = bemap.conformal_disk_map(bumpy_cap(rings=10))
    assert "crowded_mips" not in r.info["conformal_refinement"]


def test_a_stalled_equiareal_map_is_opened_by_newton_on_the_area_distortion(tree_equiareal):
    # the branching tree's twigs stay crushed under the stretch energy (area SD 0.090);
    # Newton on det J + 1/det J, never folding, opens them (0.025)
    m, r = tree_equiareal
    an = r.info["stretch_refinement"]["area_newton"]
    s = bemap.distortion_summary(m, r.uv)
    assert s["folds"] == 0
    assert s["area_sd"] == pytest.approx(an["area_sd_after"], abs=1e-12)
    assert an["area_sd_after"] < 0.5 * an["area_sd_before"] and s["area_sd"] < 0.04
    assert r.info["convergence"]["stage"] == "area_newton"


def test_the_mips_descent_with_nothing_free_returns_the_map():
    from bemap.parameterization._newton import minimise_mips
    from bemap.shapes import bumpy_cap

    m = bumpy_cap(rings=6)
    z = bemap.conformal_disk_map(m).uv @ np.array([1.0, 1j])
    out, info = minimise_mips(m, z, np.ones(m.n_vertices, dtype=bool))
    assert np.array_equal(out, z) and out is not z
    assert info["iterations"] == 0 and info["moved_vertices"] == 0
    with pytest.raises(ValueError, match="measure"):
        minimise_mips(m, z, np.zeros(m.n_vertices, dtype=bool), measure="volume")
