"""What the default mode does once the iteration has made its map (private kernel).

The conformal refinement (`conformal_refinement`), and the fallbacks for shapes whose
limbs the iteration shrinks below what it can resolve: the conformal map with a
floor on its boundary scale factors (`representable_conformal`), the equiareal map
from its start (`equiareal_from_start`) and the balanced map from the arc-length
start (`balanced_from_arclength`); then the report of how the map's last stage
stopped (`convergence`). The public maps (`bemap.parameterization.maps`) call them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bemap.mesh.core import TriMesh
from bemap.operators.geometry import count_folds
from bemap.parameterization._engine import STOPS, Engine, initial_map
from bemap.parameterization._folds import fold_free, minimise_mips
from bemap.parameterization._refine import (
    boundary_first_disk,
    conformal_correction,
    map_measures,
    optimise_conformal_boundary,
)
from bemap.parameterization._stretch import minimise_stretch
from bemap.parameterization._system import DiskSystem, to_uv

__all__ = [
    "FAR_FROM_EQUIAREAL",
    "SCALE_FLOORS",
    "balanced_from_arclength",
    "conformal_refinement",
    "convergence",
    "equiareal_from_start",
    "representable_conformal",
]


def convergence(info: dict[str, Any], stop: str, iterations: int) -> dict[str, Any]:
    """Whether the stage that made the map stopped at its own tolerance, and why it stopped.

    ``converged`` is True when the stage stopped because no step it can take lowers
    its energy by more than its tolerance ("converged", or "stationary" where a line
    search finds no lower energy), False at an iteration limit or at a step that
    raised the energy (the published stop of (2.7)-(2.10)).

    The stage is the last one that set the map: the conformal refinement's boundary
    L-BFGS or the boundary-first iteration, the equiareal map's L-BFGS stage or its
    fixed-point fallback, else the g(beta) evaluation of (2.7)-(2.10).
    """
    cr = info.get("conformal_refinement")
    sr = info.get("stretch_refinement")
    af = info.get("arclength_fallback")
    if af is not None and af["kept"]:
        return _stopped("fixed_point", af["stop"],
                        f"(2.7)-(2.10) from the arc-length start at beta* (the map from the "
                        f"dipole start folded {af['folded_map']['folds']} faces beyond repair), "
                        f"steps accepted: {af['iterations']}: {STOPS[af['stop']]}")
    if cr is not None and cr["start"] in ("boundary_first", "boundary_first_floored"):
        if cr["start"] == "boundary_first_floored":
            sf, mi = cr["scale_floor"], cr["mips"]
            return _stopped("mips", mi["stop"],
                            f"Newton on the MIPS energy from the boundary-first map with the "
                            f"boundary's scale held above exp(-{sf['floor']:g}) (the conformal "
                            f"map folded {sf['folded_map']['folds']} faces below double "
                            f"precision), iterations: {mi['iterations']}: "
                            f"{_LBFGS_STOPS[mi['stop']]}")
        bf = cr["boundary_first"]
        why = (f"{bf['iterations']} scale-factor iterations, by design (the last changed u "
               f"by {bf['last_change']:.2g}; the iteration then drifts along the disk's "
               "Moebius maps)")
        return _stopped("boundary_first", "max_iter", why)
    if cr is not None:
        lb = cr["boundary_lbfgs"]
        why = (f"L-BFGS on the boundary angles, iterations: {lb['iterations']}: "
               f"{_LBFGS_STOPS[lb['stop']]} ({lb['message'].strip()})")
        if "discarded" in lb:
            why += f"; its map was discarded: {lb['discarded']}"
        return _stopped("conformal_boundary", lb["stop"], why)
    if sr is not None and (sr.get("from_start", {}).get("kept") or not sr["fallback"]):
        fs = sr["from_start"] if sr.get("from_start", {}).get("kept") else sr
        where = (" from the start map (its map was more equiareal than the finished one)"
                 if fs is not sr else "")
        return _stopped("stretch_lbfgs", fs["stop"],
                        f"L-BFGS on the stretch energy{where}, iterations: "
                        f"{fs['iterations']}: {_LBFGS_STOPS[fs['stop']]}")
    if sr is not None:
        stop, iterations = sr["fallback_stop"], sr["fallback_steps"]
    return _stopped("fixed_point", stop, f"(2.7)-(2.10), steps accepted: {iterations}: "
                                         f"{STOPS[stop]}")


def _stopped(stage: str, stop: str, why: str) -> dict[str, Any]:
    """The convergence report: converged when the stage found no step that lowers its energy
    by more than its tolerance."""
    return {"stage": stage, "converged": stop in ("converged", "stationary"), "stop": stop,
            "why": why}


_LBFGS_STOPS = {"max_iter": "the iteration limit",
                "converged": "a step lowered the energy by less than the tolerance",
                "stationary": "no step along the search direction lowers the energy"}


def balanced_from_arclength(mesh: TriMesh, system: DiskSystem, beta: float, z: np.ndarray,
                            folds: int, E: float, info: dict[str, Any], *, mass_centre: str,
                            max_iter: int, energy_rtol: float
                            ) -> tuple[np.ndarray, int, float]:
    """A fold-free balanced map in place of one that folds after the repair.

    The dipole start of (2.5) is nearly conformal: on a shape whose limbs it shrinks
    below double precision (a starfish whose tips map to 1e-20), the iteration at
    beta* folds them beyond repair. The iteration (2.7)-(2.10) at the same beta is
    then run from the arc-length start, which does not shrink the limbs, and
    repaired; its map is kept when it is fold-free (``info["arclength_fallback"]``:
    the folded map's folds and measures, and the fallback's). beta* is not searched
    again.
    """
    f0 = initial_map(mesh, system, mass_centre=mass_centre, boundary_init="arclength")
    engine = Engine(system, f0, max_iter=max_iter, energy_rtol=energy_rtol)
    ev = engine.run(beta)
    cand = ev.map
    if count_folds(to_uv(cand), mesh.faces):
        w, _ = engine.weights(beta, cand)
        cand, _ = fold_free(system, cand, w, theta=min(beta, 0.9))
    left = count_folds(to_uv(cand), mesh.faces)
    info["arclength_fallback"] = {"folded_map": {"folds": folds, **map_measures(mesh, z)},
                                  "iterations": ev.iterations, "stop": ev.stop,
                                  "folds": left, **map_measures(mesh, cand),
                                  "kept": left == 0}
    if left:
        return z, folds, E
    return cand, 0, engine.weights(beta, cand)[1]


#: the stretch energy's excess R - 1 above which the equiareal map is also run from its start
#: (<= 0.005 on the 31 benchmark meshes; 0.08 to 0.8 on the hard shapes)
FAR_FROM_EQUIAREAL = 0.05


def equiareal_from_start(engine: Engine, z: np.ndarray, folds: int, info: dict[str, Any],
                         lbfgs_iter: int) -> tuple[np.ndarray, int]:
    """When the equiareal map went wrong: L-BFGS from the start map as well.

    On shapes with thin limbs the steps (2.7)-(2.10) fold the limbs at once, and the
    map finished from there still folds and is repaired; on a long tube, whose start
    shrinks the far end below double precision, the finish stalls far from equiareal
    (an excess above `FAR_FROM_EQUIAREAL`). L-BFGS on the stretch energy from the
    fold-free start, taking no step that folds a face, is the other candidate; the
    map with the lower area-ratio SD (4.2) is kept, the fold-free one if only one is
    (``info["stretch_refinement"]["from_start"]``).
    """
    s = engine.sys
    F = s.mesh.faces
    if count_folds(to_uv(engine.f0), F):
        return z, folds
    ws, _ = engine.stretch_ratio(engine.f0)
    cand, ci = minimise_stretch(s, engine.f0, ws, engine.surface_area, max_iter=lbfgs_iter,
                                rtol=0.0, failures=engine.failures, guard=True)
    mine, theirs = map_measures(s.mesh, cand)["area_sd"], map_measures(s.mesh, z)["area_sd"]
    kept = folds > 0 or mine < theirs
    info["stretch_refinement"]["from_start"] = {
        "iterations": ci["iterations"], "stop": ci["stop"], "area_sd": mine,
        "repaired_area_sd": theirs, "kept": kept}
    return (cand, 0) if kept else (z, folds)


#: the boundary-first map's floors on log scale factors tried, in turn, when the conformal
#: map folds even after the repair (exp(-25) = 1.4e-11 of the disk ... exp(-10) = 4.5e-5)
SCALE_FLOORS = (25.0, 20.0, 15.0, 10.0)


def representable_conformal(mesh: TriMesh, system: DiskSystem, z: np.ndarray, folds: int,
                            info: dict[str, Any]) -> tuple[np.ndarray, int]:
    """A fold-free map in place of a conformal map that folds after the repair.

    Where a conformal map shrinks a limb below what double precision resolves (a
    starfish whose tips map to 1e-20 of the disk), no repair can unfold it. The
    boundary-first map is then made with its boundary scale factors held above
    ``-floor`` (`SCALE_FLOORS`, the largest first), and the first that is fold-free
    is the start of a projected Newton descent of the scale-free MIPS energy that
    never folds a face (`bemap.parameterization._folds.minimise_mips`): the
    floor's harmonic interior squeezes the limbs' triangles, which this descent
    opens again, putting the distortion into area instead of angles (the L = 3
    starfish: angle mean 28.07 -> 18.23). ``info["conformal_refinement"]
    ["scale_floor"]`` reports the floor and ``["mips"]`` the descent.
    """
    F = mesh.faces
    for floor in SCALE_FLOORS:
        z_f, first = boundary_first_disk(mesh, system, floor=floor)
        if count_folds(to_uv(z_f), F) == 0:
            cr = info["conformal_refinement"]
            cr["scale_floor"] = {"floor": floor, "folded_map": {
                "folds": folds, **map_measures(mesh, z)}, **first}
            z_f, cr["mips"] = minimise_mips(mesh, z_f, system.is_b, backend=system.backend)
            cr["start"] = "boundary_first_floored"
            return z_f, count_folds(to_uv(z_f), F)
    return z, folds


def conformal_refinement(mesh: TriMesh, system: DiskSystem, z: np.ndarray
                         ) -> tuple[np.ndarray, dict[str, Any]]:
    """The boundary by L-BFGS, then the L1-reweighted interior (`_refine`).

    When that map still folds (a shape whose limbs map to exponentially small
    arcs: the energy no longer sees them), the boundary-first map, corrected the
    same way, replaces it if it folds no more faces and is more conformal.
    """
    F = mesh.faces
    folds_in = count_folds(to_uv(z), F)
    z_b, solves, lbfgs = optimise_conformal_boundary(system, z)
    if count_folds(to_uv(z_b), F) <= folds_in:
        z = z_b
    else:
        lbfgs["discarded"] = "it folded more faces than its start"
    z, corr = conformal_correction(mesh, system, z, backend=system.backend)
    corr["boundary_solves"] = solves
    corr["boundary_lbfgs"] = lbfgs
    corr["start"] = "bem"
    folds = count_folds(to_uv(z), F)
    if folds:
        z_f, first = boundary_first_disk(mesh, system)
        raw = map_measures(mesh, z_f)["angle_mean"]
        first["angle_mean_uncorrected"] = raw
        # the correction lowers a map's angle mean by at most 2.5x on the benchmark meshes:
        # a candidate 3x worse than the map at hand is not corrected (the face scans)
        kept = raw < 3.0 * corr["angle_mean_after"]
        if kept:
            z_f, corr_f = conformal_correction(mesh, system, z_f, backend=system.backend)
            folds_f = count_folds(to_uv(z_f), F)
            first.update(folds=folds_f, angle_mean=corr_f["angle_mean_after"])
            kept = folds_f <= folds and corr_f["angle_mean_after"] < corr["angle_mean_after"]
        if kept:
            corr_f.update(start="boundary_first", boundary_solves=solves, boundary_lbfgs=lbfgs,
                          bem={"folds": folds, "angle_mean": corr["angle_mean_after"]})
            z, corr = z_f, corr_f
        corr["boundary_first"] = first
    return z, corr
