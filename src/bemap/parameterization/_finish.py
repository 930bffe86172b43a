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
from bemap.operators.geometry import count_folds, map_measures, signed_areas
from bemap.parameterization._engine import STOPS, Engine, initial_map
from bemap.parameterization._folds import fold_free, grow_rings
from bemap.parameterization._newton import minimise_mips
from bemap.parameterization._refine import (
    boundary_first_disk,
    conformal_correction,
    optimise_conformal_boundary,
)
from bemap.parameterization._stretch import minimise_stretch
from bemap.parameterization._system import DiskSystem, to_uv

__all__ = [
    "AREA_NEWTON_ITER",
    "CORRECTION_ITER",
    "CROWDED",
    "FAR_FROM_EQUIAREAL",
    "SCALE_FLOORS",
    "balanced_from_arclength",
    "conformal_refinement",
    "convergence",
    "crowded_mips",
    "equiareal_from_start",
    "representable_conformal",
]


def convergence(info: dict[str, Any], stop: str, iterations: int) -> dict[str, Any]:
    """Whether the stage that made the map stopped at its own tolerance, and why it stopped.

    ``converged`` is True when the stage stopped because no step it can take lowers
    its energy by more than its tolerance ("converged", or "stationary" where a line
    search finds no lower energy), False at an iteration limit or at a step that
    raised the energy (the published stop of (2.7)-(2.10)). ``normal`` is True for every
    stop the method is designed to make (the paper's rule and the iteration limits
    included), False where a solver failed and the last good map was kept.

    The stage is the last one that set the map: the conformal refinement's boundary
    L-BFGS, the boundary-first iteration or a MIPS Newton descent, the equiareal map's
    L-BFGS stage, its Newton descent or its fixed-point fallback, else the g(beta)
    evaluation of (2.7)-(2.10).
    """
    cr = info.get("conformal_refinement")
    sr = info.get("stretch_refinement")
    af = info.get("arclength_fallback")
    if af is not None and af["kept"]:
        return _stopped("fixed_point", af["stop"],
                        f"(2.7)-(2.10) from the arc-length start at beta* (the map from the "
                        f"dipole start folded {af['folded_map']['folds']} faces beyond repair), "
                        f"steps accepted: {af['iterations']}: {STOPS[af['stop']]}")
    if cr is not None and cr["start"] == "boundary_first_floored":
        sf = cr["scale_floor"]
        return _newton("mips", cr["mips"],
                       f"the MIPS energy from the boundary-first map with the boundary's "
                       f"scale held above exp(-{sf['floor']:g}) (the conformal map folded "
                       f"{sf['folded_map']['folds']} faces below double precision)")
    if cr is not None and cr.get("crowded_mips", {}).get("kept"):
        mi = cr["crowded_mips"]
        return _newton("mips", mi, f"the MIPS energy of the crowded faces "
                                   f"({mi['moved_vertices']} vertices moved)")
    if cr is not None and cr["start"] == "boundary_first":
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
    if sr is not None and sr.get("area_newton", {}).get("best_iteration"):
        an = sr["area_newton"]
        return _newton("area_newton", an, f"the area distortion after the stretch energy "
                                          f"stalled ({an['moved_vertices']} vertices moved)")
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
            "normal": stop != "solver", "why": why}


def _newton(stage: str, info: dict[str, Any], what: str) -> dict[str, Any]:
    """The convergence report of a `minimise_mips` descent of `what`."""
    return _stopped(stage, info["stop"], f"Newton on {what}, iterations: {info['iterations']}: "
                                         f"{_LBFGS_STOPS[info['stop']]}")


_LBFGS_STOPS = {"max_iter": "the iteration limit",
                "converged": "a step lowered the energy by less than the tolerance",
                "stationary": "no step along the search direction lowers the energy",
                "no_progress": "steps no longer lowered the measure it keeps"}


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
    info["arclength_fallback"] = {"folded_map": {"folds": folds,
                                                 **map_measures(mesh, to_uv(z))},
                                  "iterations": ev.iterations, "stop": ev.stop,
                                  "folds": left, **map_measures(mesh, to_uv(cand)),
                                  "kept": left == 0}
    if left:
        return z, folds, E
    return cand, 0, engine.weights(beta, cand)[1]


#: the stretch energy's excess R - 1 above which the equiareal map is also run from its start
#: (<= 0.005 on the 31 benchmark meshes; 0.08 to 0.8 on the hard shapes)
FAR_FROM_EQUIAREAL = 0.05


def equiareal_from_start(engine: Engine, z: np.ndarray, folds: int, info: dict[str, Any],
                         lbfgs_iter: int) -> tuple[np.ndarray, int]:
    """When the equiareal map went wrong: L-BFGS from the start map as well, then Newton.

    On shapes with thin limbs the steps (2.7)-(2.10) fold the limbs at once, and the
    map finished from there still folds and is repaired; on a long tube, whose start
    shrinks the far end below double precision, the finish stalls far from equiareal
    (an excess above `FAR_FROM_EQUIAREAL`). L-BFGS on the stretch energy from the
    fold-free start, taking no step that folds a face, is the other candidate; the
    map with the lower area-ratio SD (4.2) is kept, the fold-free one if only one is
    (``info["stretch_refinement"]["from_start"]``).

    Both stall for the same reason: the stretch energy weighs a face by its image
    area, so faces shrunk by orders of magnitude barely pull. The kept map, when
    fold-free, is then finished by projected Newton on the scale-free area
    distortion ``det J + 1 / det J`` (`minimise_mips` with ``measure="area"``,
    `AREA_NEWTON_ITER` steps, never folding, ended after 20 without a lower area SD;
    its iterate with the lowest area SD),
    which does pull them open: the L = 3 starfish's area SD 0.474 -> 0.066
    (``info["stretch_refinement"]["area_newton"]``).
    """
    s = engine.sys
    F = s.mesh.faces
    sr = info["stretch_refinement"]
    if not count_folds(to_uv(engine.f0), F):
        ws, _ = engine.stretch_ratio(engine.f0)
        cand, ci = minimise_stretch(s, engine.f0, ws, engine.surface_area,
                                    max_iter=lbfgs_iter, rtol=0.0, failures=engine.failures,
                                    guard=True)
        mine = map_measures(s.mesh, to_uv(cand))["area_sd"]
        theirs = map_measures(s.mesh, to_uv(z))["area_sd"]
        kept = folds > 0 or mine < theirs
        sr["from_start"] = {"iterations": ci["iterations"], "stop": ci["stop"],
                            "area_sd": mine, "repaired_area_sd": theirs, "kept": kept}
        if kept:
            z, folds = cand, 0
    if not folds:
        z, sr["area_newton"] = minimise_mips(s.mesh, z, s.is_b, max_iter=AREA_NEWTON_ITER,
                                             measure="area", patience=20,
                                             backend=s.backend)
    return z, folds


#: Newton steps on the area distortion of an equiareal map that stalled
AREA_NEWTON_ITER = 80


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
    never folds a face (`bemap.parameterization._newton.minimise_mips`): the
    floor's harmonic interior squeezes the limbs' triangles, which this descent
    opens again, putting the distortion into area instead of angles (the L = 3
    starfish: angle mean 28.07 -> 18.22). ``info["conformal_refinement"]
    ["scale_floor"]`` reports the floor and ``["mips"]`` the descent.
    """
    F = mesh.faces
    for floor in SCALE_FLOORS:
        z_f, first = boundary_first_disk(mesh, system, floor=floor)
        if count_folds(to_uv(z_f), F) == 0:
            cr = info["conformal_refinement"]
            cr["scale_floor"] = {"floor": floor, "folded_map": {
                "folds": folds, **map_measures(mesh, to_uv(z))}, **first}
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
    z, corr = conformal_correction(mesh, system, z, iterations=CORRECTION_ITER,
                                   backend=system.backend)
    corr["boundary_solves"] = solves
    corr["boundary_lbfgs"] = lbfgs
    corr["start"] = "bem"
    folds = count_folds(to_uv(z), F)
    if folds:
        z_f, first = boundary_first_disk(mesh, system)
        raw = map_measures(mesh, to_uv(z_f))["angle_mean"]
        first["angle_mean_uncorrected"] = raw
        # the correction lowers a map's angle mean by at most 2.5x on the benchmark meshes:
        # a candidate 3x worse than the map at hand is not corrected (the face scans)
        kept = raw < 3.0 * corr["angle_mean_after"]
        if kept:
            z_f, corr_f = conformal_correction(mesh, system, z_f, iterations=CORRECTION_ITER,
                                               backend=system.backend)
            folds_f = count_folds(to_uv(z_f), F)
            first.update(folds=folds_f, angle_mean=corr_f["angle_mean_after"])
            kept = folds_f <= folds and corr_f["angle_mean_after"] < corr["angle_mean_after"]
        if kept:
            corr_f.update(start="boundary_first", boundary_solves=solves, boundary_lbfgs=lbfgs,
                          bem={"folds": folds, "angle_mean": corr["angle_mean_after"]})
            z, corr, folds = z_f, corr_f, folds_f
        corr["boundary_first"] = first
    if not folds and corr["iterations"] < CORRECTION_ITER:
        z, corr["crowded_mips"] = crowded_mips(mesh, system, z)
    return z, corr


#: reweighted solves of the conformal correction (`_refine.conformal_correction`)
CORRECTION_ITER = 4
#: a face is crowded when the map gives it less than this share of its surface share
CROWDED = 1e-6


def crowded_mips(mesh: TriMesh, system: DiskSystem, z: np.ndarray
                 ) -> tuple[np.ndarray, dict[str, Any]]:
    """A few MIPS Newton steps on the crowded part of a fold-free conformal map.

    Where a map shrinks a limb by orders of magnitude, the conformal correction's
    face weights 1 / (|f(tau)| |mu|) span more than double precision can balance in
    one system, and its reweighted solves stop lowering the angle mean early (the
    fingers of L/r >= 10 keep none of its 4; the starfish, the tree and david_head_open
    one). There the scale-free MIPS descent
    (`minimise_mips`, 5 steps, never folding) moves the vertices of the crowded faces
    (`CROWDED`) and two rings around them; its best iterate is kept, so the angle
    mean never rises. ``info`` is the descent's, with ``kept``.
    """
    F = mesh.faces
    uv = to_uv(z)
    a2 = np.abs(signed_areas(uv, F))
    a3 = mesh.double_areas
    crowded = (a2 / a2.sum()) < CROWDED * (a3 / a3.sum())
    region = np.zeros(mesh.n_vertices, dtype=bool)
    region[F[crowded].ravel()] = True
    fixed = ~grow_rings(mesh, region, 2) | system.is_b
    if fixed.all():
        return z, {"kept": False, "moved_vertices": 0}
    out, info = minimise_mips(mesh, z, fixed, max_iter=5, backend=system.backend)
    info["kept"] = info["best_iteration"] > 0
    return out, info
