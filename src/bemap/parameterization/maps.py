r"""The public BEM disk maps: balanced (beta*), conformal (beta = 0) and equiareal (beta = 1).

Implements Algorithm 1 of the paper: the initial map (2.4)-(2.6), the iteration
(2.7)-(2.10) on the balanced Laplacian (2.3) (`bemap.parameterization._engine`), and
the search for :math:`\beta^* = \arg\max_\beta g(\beta)`
(`bemap.parameterization.search`).

Each map is one short pipeline, `_bem`: `_start` (checks, the disk systems, the initial
map, then the search or the iteration at a fixed beta), the method's own finish, the
report. With ``paper=True`` the finishes count the folds and change nothing: the
algorithm exactly as published, with the conventions of ``shared/paper/NOTES.md`` that reproduce
Table 4.1. By default (``paper=False``) each map finishes in steps of its own:

balanced (`_finish_balanced`)
    a beta* at a bound said (`BetaAtBoundWarning`), fold repair that keeps the map
    (`bemap.parameterization._folds`), and a restart from the arc-length boundary where
    an interior beta still folds (`bemap.parameterization._finish`);
conformal (`_finish_conformal`)
    the boundary angles, the scale factors and the interior refined
    (`bemap.parameterization._refine`, the Newton MIPS finisher of
    `bemap.parameterization._newton`), fold repair, and a representable map where the
    refined one still folds;
equiareal (`_finish_equiareal`)
    L-BFGS on the stretch energy and a polish (`bemap.parameterization._stretch`), fold
    repair, and L-BFGS from the start map where the map folded or stalled.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from bemap.errors import FoldoverWarning, NotWellConditionedWarning
from bemap.mesh.checks import require_disk, require_well_conditioned
from bemap.mesh.core import TriMesh, unit_scaled
from bemap.operators.geometry import count_folds, map_measures
from bemap.parameterization._engine import STOPS, Engine, initial_map
from bemap.parameterization._finish import (
    FAR_FROM_EQUIAREAL,
    balanced_from_arclength,
    conformal_refinement,
    convergence,
    equiareal_from_start,
    representable_conformal,
)
from bemap.parameterization._folds import fold_free
from bemap.parameterization._registry import BEMReport, DiskMap, GEvaluation, register_method
from bemap.parameterization._stretch import finish_equiareal
from bemap.parameterization._system import DiskSystem, to_uv
from bemap.parameterization.search import near_bound, search_beta
from bemap.solvers.threads import blas_single_thread

__all__ = [
    "BetaAtBoundWarning",
    "balanced_disk_map",
    "check_beta",
    "conformal_disk_map",
    "equiareal_disk_map",
]


#: the default equiareal map's fixed-point steps (2.7)-(2.10), then its L-BFGS steps
EQUIAREAL_ITER = 5
STRETCH_ITER = 30
#: fixed-point steps in all when the L-BFGS stage folds faces and is discarded
FALLBACK_ITER = 60


class BetaAtBoundWarning(UserWarning):
    """g(beta) is monotone on [0, 1], so beta* is a bound and balances nothing."""


@dataclass(frozen=True)
class _Options:
    """What every BEM map takes, validated once (`_options`)."""

    method: str
    paper: bool
    max_iter: int
    mass_centre: str
    boundary_init: str
    backend: str
    allow_ears: bool
    energy_rtol: float = 0.0


def _options(method: str, *, paper: Any, max_iter: Any, mass_centre: str,
             boundary_init: str, backend: str, allow_ears: bool,
             energy_rtol: Any = 0.0) -> _Options:
    """Check the options a BEM map shares before any work (`ValueError` names the bad one)."""
    if not isinstance(paper, bool | np.bool_):
        raise ValueError(f"paper must be True or False, got {paper!r}")
    if isinstance(max_iter, bool | np.bool_) or not isinstance(max_iter, int | np.integer) \
            or max_iter < 1:
        raise ValueError(f"max_iter must be an integer >= 1, got {max_iter!r}")
    if mass_centre not in ("vertex", "area"):
        raise ValueError(f"mass_centre must be 'vertex' or 'area', got {mass_centre!r}")
    if boundary_init not in ("dipole", "arclength"):
        raise ValueError(f"boundary_init must be 'dipole' or 'arclength', got {boundary_init!r}")
    rtol = _real(energy_rtol, "energy_rtol")
    if not 0.0 <= rtol < 1.0:
        raise ValueError(f"energy_rtol must be in [0, 1), got {energy_rtol!r}")
    return _Options(method, bool(paper), int(max_iter), mass_centre, boundary_init, backend,
                    bool(allow_ears), rtol)


def _real(value: Any, name: str) -> float:
    """`value` as a finite float; bools, strings and NaN are refused."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | float | np.number):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    if not np.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def check_beta(beta: Any) -> float | str:
    """``"auto"`` or a real number in [0, 1] (not a bool).

    Raises
    ------
    ValueError
        For anything else.

    Examples
    --------
    >>> check_beta(0.25), check_beta("auto")
    (0.25, 'auto')
    """
    if isinstance(beta, str):
        if beta == "auto":
            return beta
        raise ValueError(f"beta must be a number in [0, 1] or 'auto', got {beta!r}")
    b = _real(beta, "beta")
    if not 0.0 <= b <= 1.0:
        raise ValueError(f"beta must be in [0, 1] or 'auto', got {beta!r}")
    return b


@dataclass
class _Run:
    """One BEM map in the making: its prepared systems, the engine, the map `z` with its
    energy `E` and fold count, and its report `info`. The finishing steps of each method
    (`_finish_balanced`, `_finish_conformal`, `_finish_equiareal`) move `z` on."""

    opt: _Options
    mesh: TriMesh            # unit-scaled
    input_mesh: TriMesh
    boundary: np.ndarray
    system: DiskSystem
    engine: Engine
    beta: float
    searched: bool
    best: Any                # the engine's Evaluation at beta
    z: np.ndarray
    E: float
    info: dict[str, Any]
    xatol: float = 1e-4
    folds: int = 0
    times: list[float] = field(default_factory=list)

    def energy(self, beta: float) -> None:
        """E_beta of the current map."""
        self.E = self.engine.weights(beta, self.z)[1]

    def repair_folds(self) -> None:
        """Count the folds of the BEM map (``folds_bem``) and, in the default mode, repair
        them keeping the map (`bemap.parameterization._folds.fold_free`)."""
        self.folds = count_folds(to_uv(self.z), self.mesh.faces)
        self.info["folds_bem"] = self.folds
        if self.opt.paper or not self.folds:
            return
        w, _ = self.engine.weights(self.beta, self.z)
        # the barrier keeps the shape (MIPS) term for the conformal end, adds area for beta > 0
        before = map_measures(self.mesh, to_uv(self.z))
        self.z, repair = fold_free(self.system, self.z, w, theta=min(self.beta, 0.9))
        repair["measures_before"] = before
        repair["measures_after"] = map_measures(self.mesh, to_uv(self.z))
        self.info["fold_repair"] = repair
        self.energy(self.beta)
        self.folds = repair["folds_after"]


def _start(mesh: TriMesh, opt: _Options, *, beta: float | str, xatol: float, ratio: bool,
           callback: Callable[[GEvaluation], None] | None) -> _Run:
    """Validate the mesh, build its systems once and the initial map (2.4)-(2.6), then
    search beta* (``beta="auto"``) or take `beta`, and iterate (2.7)-(2.10) there."""
    t0 = time.perf_counter()
    scaled = unit_scaled(mesh)   # the maps are scale-free: a mesh in units of 1e100 maps too
    boundary = require_disk(scaled)
    wc = require_well_conditioned(scaled, boundary, allow_ears=opt.allow_ears)
    if wc.ears.size:
        warnings.warn(
            f"{wc.ears.size} boundary vertices have no interior neighbour (ears, outside the "
            f"paper's Definition 3.1), first: {wc.ears[:5].tolist()}; they are kept; remove "
            "them with bemap.remove_ears (--remove-ears on param and remesh) if they fold",
            NotWellConditionedWarning, stacklevel=4)
    system = DiskSystem(scaled, boundary, backend=opt.backend)
    f0 = initial_map(scaled, system, mass_centre=opt.mass_centre, boundary_init=opt.boundary_init)
    info: dict[str, Any] = {"mode": "paper" if opt.paper else "default",
                            "backend": system.backend, "ears": wc.ears.tolist()}
    t1 = time.perf_counter()
    engine = Engine(system, f0, max_iter=opt.max_iter, energy_rtol=opt.energy_rtol,
                    ratio=ratio, paper=opt.paper, callback=callback)
    with blas_single_thread():
        if beta == "auto":
            beta_v = search_beta(lambda b: engine.run(b).energy, paper=opt.paper, xatol=xatol)
        else:
            beta_v = float(beta)
        best = engine.run(beta_v)
    if engine.objective:
        info["objective"] = {"name": "E_S |M| / |f(M)|^2", "values": list(engine.objective)}
    if engine.failures:
        info["solver_recovered"] = engine.failures
        warnings.warn(f"a factorization of L_beta failed during the iteration "
                      f"({engine.failures[0]}); the last good map was kept",
                      NotWellConditionedWarning, stacklevel=4)
    info["stop"] = best.stop
    if best.iterations == 0:
        info["note_start_map"] = (f"the map is the initial map: {STOPS[best.stop]}")
    return _Run(opt, scaled, mesh, boundary, system, engine, beta_v, beta == "auto", best,
                best.map, best.energy, info, xatol=xatol, times=[t0, t1])


def _bem(mesh: TriMesh, opt: _Options, *, finish: Callable[[_Run], None],
         beta: float | str, xatol: float = 1e-4, ratio: bool = False,
         callback: Callable[[GEvaluation], None] | None = None) -> DiskMap:
    """One BEM map: `_start` (prepare, search beta* or take `beta`, iterate), the method's
    own `finish`, then the report.

    `ratio` drives the beta = 1 iteration by the scale-free stretch energy (the default
    equiareal map, `bemap.parameterization._stretch`).
    """
    run = _start(mesh, opt, beta=beta, xatol=xatol, ratio=ratio, callback=callback)
    finish(run)
    if run.folds:
        warnings.warn(f"the {opt.method} map has {run.folds} folded faces", FoldoverWarning,
                      stacklevel=3)
    t0, t1, t2 = run.times[:3]
    t3 = time.perf_counter()
    info = run.info
    info["convergence"] = convergence(info, run.best.stop, run.best.iterations)
    info["factorizations"] = run.system.factorizations
    info["folds"] = run.folds
    bem = BEMReport(beta=run.beta, energy=float(run.E), iterations=run.best.iterations,
                    energies=run.best.energies,
                    evaluations=run.engine.evaluations() if run.searched else ())
    return DiskMap(mesh=run.input_mesh, uv=to_uv(run.z), boundary=run.boundary,
                   method=opt.method, bem=bem,
                   seconds={"initial": t1 - t0, "search": t2 - t1, "fold_repair": t3 - t2,
                            "total": t3 - t0},
                   info=info)


def _finish_balanced(run: _Run) -> None:
    """Say when beta* is at a bound, repair the folds, and, where a map at an interior
    beta still folds, run the iteration again from the arc-length start."""
    run.times.append(time.perf_counter())
    near = near_bound(run.xatol)
    run.info["beta_at_bound"] = run.searched and not near <= run.beta <= 1.0 - near
    if run.info["beta_at_bound"]:
        _say_at_bound(run)
    with blas_single_thread():
        run.repair_folds()
    if run.folds and not run.opt.paper and 0.0 < run.beta < 1.0:
        run.z, run.folds, run.E = balanced_from_arclength(
            run.mesh, run.system, run.beta, run.z, run.folds, run.E, run.info,
            mass_centre=run.opt.mass_centre, max_iter=run.opt.max_iter,
            energy_rtol=run.opt.energy_rtol)


def _say_at_bound(run: _Run) -> None:
    """A searched beta* at a bound: the note and its `BetaAtBoundWarning`."""
    b = run.beta
    stops = [ev.iterations for ev in run.engine.evaluations()]
    end, other = ("conformal", "area") if b < 0.5 else ("equiareal", "angle")
    msg = (f"beta* = {b:.4f} is at a bound: g(beta) = min E_beta is largest at "
           f"the {end} end ({'de' if b < 0.5 else 'in'}creasing across [0, 1], "
           f"{len(stops)} evaluations), so no balance is found and the map is the "
           f"{end} map. Its {other} distortion may still be large (a closed surface "
           "opened at a seam or a small puncture, a long limb); to trade some of it, "
           "choose a balance yourself: --beta VALUE (beta=VALUE in Python)")
    run.info["note"] = msg
    warnings.warn(msg, BetaAtBoundWarning, stacklevel=5)


def _finish_conformal(run: _Run, *, refine: bool) -> None:
    """The boundary angles and the interior refined (`conformal_refinement`), the folds
    repaired, and a map that still folds replaced by a representable one."""
    with blas_single_thread():
        if refine:
            run.z, run.info["conformal_refinement"] = conformal_refinement(
                run.mesh, run.system, run.z)
            run.energy(0.0)
        run.times.append(time.perf_counter())
        run.info["beta_at_bound"] = False
        run.repair_folds()
    if run.folds and refine:
        run.z, run.folds = representable_conformal(run.mesh, run.system, run.z, run.folds,
                                                   run.info)
        if not run.folds:
            run.energy(0.0)


def _finish_equiareal(run: _Run, *, stretch_iter: int) -> None:
    """L-BFGS on the stretch energy and a polish (`finish_equiareal`), the folds
    repaired, and, where the map folded or stalled far from equiareal, L-BFGS from the
    start map as well (`equiareal_from_start`)."""
    info, opt = run.info, run.opt
    with blas_single_thread():
        if stretch_iter:
            run.z, info["stretch_refinement"] = finish_equiareal(
                run.engine, run.z, lbfgs_iter=stretch_iter, rtol=opt.energy_rtol,
                fallback_iter=max(FALLBACK_ITER - opt.max_iter, 0))
            run.energy(1.0)
            extra = info["stretch_refinement"].pop("e_beta")
            info["objective"]["values"] += info["stretch_refinement"]["energies"][1:]
            run.best = replace(run.best, iterations=run.best.iterations + len(extra),
                               energies=run.best.energies + tuple(extra))
        run.times.append(time.perf_counter())
        info["beta_at_bound"] = False
        run.repair_folds()
    sr = info.get("stretch_refinement")
    if sr is not None and (info["folds_bem"] or sr["excess_after"] > FAR_FROM_EQUIAREAL):
        run.z, run.folds = equiareal_from_start(run.engine, run.z, run.folds, info,
                                                2 * stretch_iter)
        run.energy(1.0)


@register_method("balanced")
def balanced_disk_map(mesh: TriMesh, /, *, beta: float | str = "auto", paper: bool = False,
                      max_iter: int = 10, xatol: float | None = None,
                      energy_rtol: float | None = None, mass_centre: str = "vertex",
                      boundary_init: str = "dipole", backend: str = "auto",
                      allow_ears: bool = True,
                      callback: Callable[[GEvaluation], None] | None = None) -> DiskMap:
    """Balanced disk map minimizing E_beta, with beta* found automatically by default.

    Parameters
    ----------
    mesh : TriMesh
    beta : float or "auto", optional
        Balancing coefficient in [0, 1]; "auto" searches beta* = argmax g(beta):
        with ``paper=True`` by bounded Brent search (MATLAB's fminbnd), otherwise
        by `maximise_scalar` (successive parabolic interpolation from the same
        first points, which stops once the parabola's vertex is the best point:
        5-6 evaluations on the paper's meshes against fminbnd's 8-10).
    xatol : float, optional
        The search's tolerance on beta. Default: 1e-4 (MATLAB's TolX) with
        ``paper=True``, else 2e-3.
    energy_rtol : float, optional
        Also stop a g(beta) evaluation once a step lowers E_beta by less than this
        fraction. Default 0: the paper's rule only. 3e-3 halves the factorizations
        but moves beta* on the face scans enough to change the angle mean or the
        area SD by up to 7 % against ``paper=True`` (``docs/accuracy.md``); with 0
        the default map is within 1 % of the paper's wherever the paper's is
        fold-free and beta* is interior.
    callback : callable, optional
        Called with each `GEvaluation` as the beta* search proceeds (progress).
    paper, max_iter, mass_centre, boundary_init, backend, allow_ears
        See `conformal_disk_map`.

    Returns
    -------
    DiskMap
        ``uv`` (n, 2) on the unit disk, beta, E_beta, iterations, energies,
        the g(beta) evaluations and timings.

    Raises
    ------
    MeshError
        From `require_disk` / `require_well_conditioned`, before any numerical work.
    SolverError
        If a factorization fails or produces non-finite values.
    ValueError
        If `beta` is not "auto" or a real number in [0, 1] (a bool is refused), or
        another option is invalid (`max_iter` not an integer >= 1, ...).

    Warns
    -----
    BetaAtBoundWarning
        If beta* lands on a bound (g monotone).
    FoldoverWarning
        If the returned map has folded faces (only possible with ``paper=True``).

    References
    ----------
    Algorithm 1, eqs. (2.3)-(2.11) of the paper in ``shared/paper``.

    Examples
    --------
    >>> import numpy as np
    >>> from bemap.shapes import bumpy_cap
    >>> result = balanced_disk_map(bumpy_cap(rings=8))
    >>> bool(np.allclose(np.linalg.norm(result.uv[result.boundary], axis=1), 1.0))
    True
    >>> 0.0 < result.beta < 1.0
    True
    """
    beta = check_beta(beta)
    xatol = (1e-4 if paper else 2e-3) if xatol is None else _real(xatol, "xatol")
    if not 0.0 < xatol < 0.5:
        raise ValueError(f"xatol must be in (0, 0.5), got {xatol!r}")
    opt = _options("balanced", paper=paper, max_iter=max_iter, mass_centre=mass_centre,
                   boundary_init=boundary_init, backend=backend, allow_ears=allow_ears,
                   energy_rtol=0.0 if energy_rtol is None else energy_rtol)
    result = _bem(mesh, opt, finish=_finish_balanced, beta=beta, xatol=xatol, callback=callback)
    if paper or not result.info.get("beta_at_bound"):
        return result
    # beta* on a bound: the map is that end's, so it is that end's own map, refinements
    # and all (the BEM iterate at beta* = 1e-4 lacks them: on a sphere opened along a
    # meridian it is worse than the conformal map in both measures, and one of its
    # boundary edges spans 124 degrees of the circle)
    common = {"max_iter": max_iter, "mass_centre": mass_centre,
              "boundary_init": boundary_init, "backend": backend, "allow_ears": allow_ears}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        low = result.bem is not None and result.bem.beta < 0.5
        end = (conformal_disk_map if low else equiareal_disk_map)(mesh, **common)
    for w in caught:   # the mesh's own warnings (ears) were said by the search already
        if not issubclass(w.category, NotWellConditionedWarning):
            warnings.warn(w.message, w.category, stacklevel=2)
    assert end.bem is not None and result.bem is not None
    info = {**end.info, "beta_at_bound": True, "note": result.info["note"],
            "end_map": end.method, "search_factorizations": result.info.get("factorizations")}
    seconds = {**end.seconds, "search": result.seconds["total"],
               "total": result.seconds["total"] + end.seconds["total"]}
    return replace(end, method="balanced", info=info, seconds=seconds,
                   bem=replace(end.bem, evaluations=result.bem.evaluations))


@register_method("conformal")
def conformal_disk_map(mesh: TriMesh, /, *, paper: bool = False, max_iter: int = 10,
                       mass_centre: str = "vertex", boundary_init: str = "dipole",
                       backend: str = "auto", allow_ears: bool = True,
                       refine: bool | None = None) -> DiskMap:
    """Conformal disk map: BEM with beta = 0 (conformal energy minimization).

    By default (``paper=False``) the BEM map is then refined: its boundary angles
    by L-BFGS on the conformal energy E_D - |f(M)| (interior cotangent-harmonic),
    then its interior by L1-reweighted least-squares conformal solves that lower
    the mean Beltrami coefficient per face (``info["conformal_refinement"]``);
    folds are removed locally. On the paper's meshes and the face scans this is
    more conformal (angle mean (4.1)) than Choi and Lui's disk conformal map
    (``docs/accuracy.md``).

    Parameters
    ----------
    mesh : TriMesh
        A simply connected open surface (one boundary loop, Euler characteristic 1).
    paper : bool, optional
        Run Algorithm 1 exactly as published (no fold repair). Default False.
    max_iter : int, optional
        Iterations (2.7)-(2.10) per g(beta) evaluation (the paper: 10).
    mass_centre : {"vertex", "area"}, optional
        Which "mass centre" picks the face of (2.5): the vertex mean (reproduces
        Table 4.1) or the area-weighted centroid.
    boundary_init : {"dipole", "arclength"}, optional
        Initial boundary: (2.5) or arc-length spacing.
    backend : {"auto", "pardiso", "cholmod", "scipy"}, optional
        Sparse Cholesky backend.
    allow_ears : bool, optional
        Accept boundary vertices with no interior neighbour (Definition 3.1 ii).
    refine : bool, optional
        Run the refinement. Default: ``not paper``.

    Returns
    -------
    DiskMap

    Raises
    ------
    MeshError
        From `require_disk` / `require_well_conditioned`.
    SolverError
        If a factorization fails.
    ValueError
        If an option is invalid (`max_iter` not an integer >= 1, an unknown
        `mass_centre` or `boundary_init`).

    Examples
    --------
    >>> from bemap.shapes import planar_disk
    >>> result = conformal_disk_map(planar_disk(rings=6))
    >>> result.beta
    0.0
    """
    opt = _options("conformal", paper=paper, max_iter=max_iter, mass_centre=mass_centre,
                   boundary_init=boundary_init, backend=backend, allow_ears=allow_ears)
    refine = (not paper) if refine is None else bool(refine)
    if refine:   # its L-BFGS is SciPy's: loaded here, so the map's seconds time the map only
        import scipy.optimize  # noqa: F401
    return _bem(mesh, opt, beta=0.0, finish=lambda run: _finish_conformal(run, refine=refine))


@register_method("equiareal")
def equiareal_disk_map(mesh: TriMesh, /, *, paper: bool = False, max_iter: int | None = None,
                       mass_centre: str = "vertex", boundary_init: str | None = None,
                       backend: str = "auto", allow_ears: bool = True,
                       energy_rtol: float | None = None,
                       stretch_iter: int | None = None) -> DiskMap:
    """Equiareal disk map: BEM with beta = 1 (stretch energy minimization).

    By default (``paper=False``) the iteration (2.7)-(2.10) starts from the
    arc-length boundary (as SEM does; the dipole start of (2.5) is nearly conformal
    and costs area accuracy at beta = 1) and is driven by the scale-free stretch
    energy ``E_S |M| / |f(M)|^2`` (>= 1, = 1 exactly when equiareal) instead of
    the Frobenius-normalised one (which is not minimised by equiareal maps, see
    NOTES 6.7). After `max_iter` such steps (5) the energy is minimised further
    by `stretch_iter` steps of L-BFGS over the interior and the boundary angles,
    preconditioned by L_S (one factorization), and three more fixed-point steps
    (``info["stretch_refinement"]``); the fixed-point iteration alone needs about
    60 steps and ends with a higher area SD on 30 of the 31 benchmark meshes
    (``docs/accuracy.md``). If that stage folds a face, the fixed-point iteration
    goes on instead, to 60 steps in all. Folds are removed locally.

    Parameters
    ----------
    mesh : TriMesh
        A simply connected open surface (one boundary loop, Euler characteristic 1).
    paper : bool, optional
        Run Algorithm 1 exactly as published (no fold repair). Default False.
    max_iter : int, optional
        Iterations (2.7)-(2.10) per g(beta) evaluation (the paper: 10).
    mass_centre : {"vertex", "area"}, optional
        Which "mass centre" picks the face of (2.5): the vertex mean (reproduces
        Table 4.1) or the area-weighted centroid.
    boundary_init : {"dipole", "arclength"}, optional
        Initial boundary: (2.5) or arc-length spacing.
    backend : {"auto", "pardiso", "cholmod", "scipy"}, optional
        Sparse Cholesky backend.
    allow_ears : bool, optional
        Accept boundary vertices with no interior neighbour (Definition 3.1 ii).
    energy_rtol : float, optional
        Default mode's stop rule for the fixed-point steps: a step that removes
        less than this fraction of the excess ends them (default 2e-3). Ignored
        with ``paper=True``.
    stretch_iter : int, optional
        L-BFGS steps after the fixed-point ones (default 30; 0 with ``paper=True``,
        and 0 gives the fixed-point iteration alone).

    Notes
    -----
    ``max_iter`` defaults to 10 with ``paper=True`` and 5 otherwise;
    ``boundary_init`` to ``"dipole"`` with ``paper=True`` and ``"arclength"`` otherwise.

    Returns
    -------
    DiskMap

    Raises
    ------
    MeshError
        From `require_disk` / `require_well_conditioned`.
    SolverError
        If a factorization fails.
    ValueError
        If an option is invalid (`max_iter` not an integer >= 1, an unknown
        `mass_centre` or `boundary_init`).

    Examples
    --------
    >>> from bemap.shapes import bumpy_cap
    >>> equiareal_disk_map(bumpy_cap(rings=6)).beta
    1.0
    """
    if max_iter is None:
        max_iter = 10 if paper else EQUIAREAL_ITER
    if boundary_init is None:
        boundary_init = "dipole" if paper else "arclength"
    if energy_rtol is None or paper:
        energy_rtol = 0.0 if paper else 2e-3
    opt = _options("equiareal", paper=paper, max_iter=max_iter, mass_centre=mass_centre,
                   boundary_init=boundary_init, backend=backend, allow_ears=allow_ears,
                   energy_rtol=energy_rtol)
    if stretch_iter is None:
        stretch_iter = 0 if paper else STRETCH_ITER
    if isinstance(stretch_iter, bool) or not isinstance(stretch_iter, int | np.integer) \
            or stretch_iter < 0:
        raise ValueError(f"stretch_iter must be an integer >= 0, got {stretch_iter!r}")
    iters = int(stretch_iter) if not opt.paper else 0   # the stretch stage drives by ratio
    return _bem(mesh, opt, beta=1.0, ratio=not opt.paper,
                finish=lambda run: _finish_equiareal(run, stretch_iter=iters))
