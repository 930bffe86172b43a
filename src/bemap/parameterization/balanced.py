r"""Balanced energy minimization (BEM): conformal, equiareal and balanced disk maps.

Implements Algorithm 1 of the paper: the initial map (2.4)-(2.6), the iteration
(2.7)-(2.10) on the balanced Laplacian (2.3), and the search for
:math:`\beta^* = \arg\max_\beta g(\beta)` with bounded golden-section search and
parabolic interpolation (MATLAB's ``fminbnd``; SciPy's bounded Brent method) in
``paper`` mode, and with `maximise_scalar` (the same first points, parabolic steps,
an earlier stop) by default.

Two modes:

``paper=True``
    The algorithm exactly as published, with the conventions of
    ``shared/paper/NOTES.md`` that reproduce Table 4.1.
``paper=False`` (default)
    The same search, then two documented additions: a fold-aware final step
    (Tutte-Floater: positive weights and an ordered circular boundary give a
    bijective map) that removes the folds the published algorithm leaves on
    non-Delaunay scans, and an explicit report when g(beta) is monotone so that
    beta* lands on a bound (nearly developable surfaces).
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.optimize import minimize_scalar

from bemap._typing import FloatArray, IndexArray
from bemap.errors import FoldoverWarning, NotWellConditionedWarning, SolverError
from bemap.mesh.checks import require_disk, require_well_conditioned
from bemap.mesh.core import TriMesh
from bemap.operators.geometry import count_folds
from bemap.operators.laplacian import balanced_weights
from bemap.parameterization._refine import (
    conformal_correction,
    map_measures,
    near_folds,
    optimise_conformal_boundary,
    untangle,
)
from bemap.parameterization._registry import BEMReport, DiskMap, GEvaluation, register_method
from bemap.parameterization._system import DiskSystem, to_uv

__all__ = [
    "BetaAtBoundWarning",
    "balanced_disk_map",
    "conformal_disk_map",
    "count_folds",
    "equiareal_disk_map",
    "initial_disk_map",
    "maximise_scalar",
]

#: beta* within max(this, 2 xatol) of 0 or 1 is "on the bound" (fminbnd never evaluates 0 or 1)
_BOUND_TOL = 1e-3


class BetaAtBoundWarning(UserWarning):
    """g(beta) is monotone on [0, 1], so beta* is a bound and balances nothing."""


def _mass_centre_face(mesh: TriMesh, mass_centre: str) -> int:
    V, F = mesh.vertices, mesh.faces
    centroids = (np.take(V, F[:, 0], axis=0) + np.take(V, F[:, 1], axis=0)
                 + np.take(V, F[:, 2], axis=0)) / 3.0
    if mass_centre == "vertex":
        c = V.mean(axis=0)
    elif mass_centre == "area":
        a = mesh.double_areas
        c = (centroids * a[:, None]).sum(axis=0) / a.sum()
    else:
        raise ValueError(f"mass_centre must be 'vertex' or 'area', got {mass_centre!r}")
    return int(np.argmin(np.einsum("fd,fd->f", centroids - c, centroids - c)))


def _dipole_rhs(mesh: TriMesh, face: int) -> FloatArray:
    """(n, 2) right-hand side b of (2.5) (real, imaginary parts), with p_c read as v_c."""
    a, b, c = mesh.faces[face]
    va, vb, vc = mesh.vertices[[a, b, c]]
    ab = vb - va
    alpha = float(np.dot(vc - va, ab) / np.dot(ab, ab))
    h = float(np.linalg.norm(vc - (va + alpha * ab)))
    lab = float(np.linalg.norm(ab))
    rhs = np.zeros((mesh.n_vertices, 2))
    rhs[a] = (-1.0 / lab, (1.0 - alpha) / h)
    rhs[b] = (1.0 / lab, alpha / h)
    rhs[c] = (0.0, -1.0 / h)
    return rhs


def _loop_area(zb: np.ndarray) -> float:
    """Signed area enclosed by the closed polygon `zb` (shoelace)."""
    return 0.5 * float(np.sum((np.conj(zb) * np.roll(zb, -1)).imag))


def _normalise_boundary(zb: np.ndarray) -> np.ndarray:
    """Centralise, then project each boundary point radially onto the unit circle."""
    zb = zb - zb.mean()
    r = np.abs(zb)
    if not np.all(r > 0):
        raise SolverError("a boundary vertex landed on the centre during normalisation")
    return zb / r


def initial_disk_map(mesh: TriMesh, system: DiskSystem, *, mass_centre: str = "vertex",
                     boundary_init: str = "dipole") -> FloatArray:
    """(n, 2) initial map of (2.4)-(2.6): dipole boundary, then harmonic interior.

    ``boundary_init="arclength"`` uses arc-length spacing on the circle instead of (2.5).
    The result is conjugated when its total signed area is negative ((2.5) maps the
    boundary like 1/z).
    """
    return to_uv(_initial(mesh, system, mass_centre=mass_centre, boundary_init=boundary_init))


def _initial(mesh: TriMesh, system: DiskSystem, *, mass_centre: str,
             boundary_init: str) -> np.ndarray:
    B = system.B
    z = np.zeros(mesh.n_vertices, dtype=np.complex128)
    if boundary_init == "dipole":
        face = _mass_centre_face(mesh, mass_centre)
        rhs = _dipole_rhs(mesh, face)
        # L_D f = b is singular with sum(b) = 0: pin the last vertex to 0 (exact)
        full = system.solve_pinned(system.w_d, rhs, mesh.n_vertices - 1)
        z[B] = _normalise_boundary(full[B])
    elif boundary_init == "arclength":
        V = mesh.vertices
        seg = np.linalg.norm(V[np.roll(B, -1)] - V[B], axis=1)
        t = 2.0 * np.pi * np.concatenate([[0.0], np.cumsum(seg)[:-1]]) / seg.sum()
        z[B] = np.exp(1j * t)
    else:
        raise ValueError(f"boundary_init must be 'dipole' or 'arclength', got {boundary_init!r}")
    z = system.solve_interior(system.w_d, z)
    # the faces' signed areas sum to the area the boundary loop (in face orientation)
    # encloses (Green), so the loop's shoelace sum decides the orientation in O(b)
    zb = z[B]
    if _loop_area(zb) < 0:
        z = np.conj(z)
    return z


_GOLD = 0.5 * (3.0 - 5.0 ** 0.5)  # 0.381966..., the golden-section fraction


def _vertex(x: tuple[float, float, float], y: tuple[float, float, float]) -> float | None:
    """Abscissa of the vertex of the parabola through three points, None unless it is a maximum."""
    (x0, x1, x2), (y0, y1, y2) = x, y
    d1, d2 = (y1 - y0) / (x1 - x0), (y2 - y1) / (x2 - x1)
    curvature = (d2 - d1) / (x2 - x0)
    if not curvature < 0.0:
        return None
    return 0.5 * (x0 + x1) - d1 / (2.0 * curvature)


def maximise_scalar(fun: Callable[[float], float], lo: float = 0.0, hi: float = 1.0, *,
                    xatol: float = 1e-2, max_evals: int = 30) -> tuple[float, int]:
    """Maximise a smooth unimodal `fun` on [lo, hi] with few evaluations.

    Successive parabolic interpolation through the best point and its two
    neighbours, with golden-section steps where the parabola is not concave,
    points outside the bracket, or converges slowly (Brent's rule: a parabolic
    step must be shorter than half the step before last). It stops when the
    next parabolic vertex lies within `xatol` of the best evaluated point
    (fminbnd would still evaluate points until its bracket has shrunk to about
    2 `xatol`), when the bracket is narrower than 2 `xatol`, or when the best
    point is within `xatol` of a bound; when the best point is an end of the
    evaluated set it never stops on the vertex alone, since that is an
    extrapolation. The starting points are fminbnd's (``lo + 0.382 (hi - lo)``, then
    the golden step into the better side), so on a monotone `fun` it walks to
    the bound as fminbnd does.

    Parameters
    ----------
    fun : callable
        float -> float, the function to maximise (it is called at most `max_evals` times).
    lo, hi : float
        Bounds; they are never evaluated.
    xatol : float
        Absolute tolerance on the argument.
    max_evals : int
        Evaluation limit.

    Returns
    -------
    x : float
        The best *evaluated* point.
    evaluations : int

    Examples
    --------
    >>> x, n = maximise_scalar(lambda b: -(b - 0.3) ** 2, xatol=1e-3)
    >>> round(x, 3), n
    (0.3, 4)
    """
    xs: list[float] = []
    ys: list[float] = []
    steps: list[float] = []  # distance of each new point from the best point before it

    def ev(x: float) -> None:
        xs.append(float(x))
        ys.append(float(fun(float(x))))

    span = hi - lo
    ev(lo + _GOLD * span)
    ev(hi - _GOLD * span)
    if ys[0] >= ys[1]:
        ev(xs[0] - _GOLD * (xs[0] - lo))
    else:
        ev(xs[1] + _GOLD * (hi - xs[1]))
    while len(xs) < max_evals:
        order = np.argsort(xs)
        X = [xs[i] for i in order]
        Y = [ys[i] for i in order]
        k = int(np.argmax(Y))
        best = X[k]
        at_end = k in (0, len(X) - 1)
        if at_end:  # the maximum lies between the best point and the bound
            bound = lo if k == 0 else hi
            if abs(best - bound) <= xatol:
                break
            idx = [0, 1, 2] if k == 0 else [-3, -2, -1]
            v = _vertex((X[idx[0]], X[idx[1]], X[idx[2]]), (Y[idx[0]], Y[idx[1]], Y[idx[2]]))
            left, right = (bound, X[1]) if k == 0 else (X[-2], bound)
        else:
            left, right = X[k - 1], X[k + 1]
            if right - left <= 2.0 * xatol:
                break
            v = _vertex((left, best, right), (Y[k - 1], Y[k], Y[k + 1]))
            if v is not None and abs(v - best) <= xatol:
                break  # converged: the parabola's vertex is the best point, to xatol
        # Brent's safeguard: a parabolic step must be under half the step before last
        slow = v is not None and len(steps) >= 2 and abs(v - best) >= 0.5 * steps[-2]
        if (v is None or slow or not left + xatol < v < right - xatol
                or abs(v - best) <= xatol):
            # golden step into the larger side of the bracket around the best point
            v = (best + _GOLD * (right - best) if right - best > best - left
                 else best - _GOLD * (best - left))
        if min(abs(v - x) for x in xs) < 0.5 * xatol:
            break
        steps.append(abs(v - best))
        ev(v)
    k = int(np.argmax(ys))
    return xs[k], len(xs)


#: conformal shares tried, in turn, when L_beta(f) does not factor
_REGULARISATION = (1e-6, 1e-3, 1e-1)


def _regularised(system: DiskSystem, w: np.ndarray, eta: float) -> np.ndarray:
    """``w + eta (||w|| / ||L_D||) w_D``: a share eta of the conformal Laplacian."""
    return w + (eta * system.norm(w) / system.norm_d) * system.w_d


def _regularised_retry(system: DiskSystem, w: np.ndarray,
                       solve: Callable[[np.ndarray], np.ndarray],
                       failures: list[str]) -> np.ndarray:
    """``solve(w)``, retried with ever larger shares of the conformal Laplacian.

    L_beta(f) is positive semidefinite for every f, but an image that collapses a
    region numerically (a deep narrow pit, whose harmonic image is exponentially
    small) makes it singular in floating point, and the Cholesky factorization
    meets a non-positive pivot. The solve is then retried with a small share of
    L_D added (positive definite on the interior); each failure is recorded in
    `failures`.
    """
    for eta in (0.0, *_REGULARISATION):
        wt = w if eta == 0.0 else _regularised(system, w, eta)
        try:
            out = solve(wt)
        except SolverError as exc:
            failures.append(f"{exc} (conformal share {eta:g})")
            continue
        if np.isfinite(out).all():
            return out
        failures.append(f"a solve produced non-finite values (conformal share {eta:g})")
    raise SolverError("L_beta did not factor even with a 10 % share of the conformal "
                      "Laplacian added")


def _step(system: DiskSystem, w: np.ndarray, f: np.ndarray, failures: list[str]) -> np.ndarray:
    """One iteration (2.7)-(2.10) with the weights `w` of L_beta(f) (`_regularised_retry`)."""
    def solve(wt: np.ndarray) -> np.ndarray:
        new = f.copy()
        # (2.7): the boundary from the interior inverted in the unit circle, f / |f|^2
        new[system.B] = _normalise_boundary(system.solve_boundary(wt, f, invert=True))
        return system.solve_interior(wt, new)
    return _regularised_retry(system, w, solve, failures)


def _solve_interior_safe(system: DiskSystem, w: np.ndarray, z: np.ndarray,
                         failures: list[str]) -> np.ndarray:
    """`DiskSystem.solve_interior` through `_regularised_retry`."""
    return _regularised_retry(system, w, lambda wt: system.solve_interior(wt, z), failures)


class _Engine:
    """g(beta) evaluations on one mesh, sharing the factorization patterns."""

    def __init__(self, system: DiskSystem, f0: np.ndarray, *, max_iter: int,
                 energy_rtol: float = 0.0, ratio: bool = False,
                 callback: Callable[[GEvaluation], None] | None = None) -> None:
        self.sys = system
        self.ratio = ratio
        self.surface_area = 0.5 * float(system.mesh.double_areas.sum())
        self.energy_rtol = energy_rtol
        self.callback = callback
        self.f0 = f0
        self.max_iter = max_iter
        self.cache: dict[float, tuple[np.ndarray, float, int, tuple[float, ...]]] = {}
        self.order: list[float] = []
        self.failures: list[str] = []
        self.objective: tuple[float, ...] = ()  # the ratio mode's own energy per iteration

    def weights(self, beta: float, z: np.ndarray) -> tuple[np.ndarray, float]:
        """Edge weights of L_beta(f) and E_beta(f), both at the map `z`."""
        s = self.sys
        sq = s.edge_sq(z)
        e_d = 0.5 * float(np.einsum("e,e->", s.w_d, sq)) / s.norm_d
        if beta == 0.0:
            return s.w_d_normed, e_d
        ws = s.stretch_weights(z, sq)
        ns = s.norm(ws)
        w = balanced_weights(s.w_d, s.norm_d, ws, ns, beta)
        return w, (1.0 - beta) * e_d + beta * 0.5 * float(np.einsum("e,e->", ws, sq)) / ns

    def stretch_ratio(self, z: np.ndarray) -> tuple[np.ndarray, float]:
        """L_S(f)'s weights and the scale-free stretch energy E_S |M| / |f(M)|^2 (>= 1,
        = 1 exactly for an equiareal map)."""
        s = self.sys
        sq = s.edge_sq(z)
        ws = s.stretch_weights(z, sq)
        area = _loop_area(z[s.B])
        return ws, 0.5 * float(np.einsum("e,e->", ws, sq)) * self.surface_area / area ** 2

    def run(self, beta: float) -> tuple[np.ndarray, float, int, tuple[float, ...]]:
        if beta in self.cache:
            return self.cache[beta]
        s = self.sys
        f = self.f0
        ratio = self.ratio and beta == 1.0
        measure = self.stretch_ratio if ratio else (lambda zz: self.weights(beta, zz))
        w, E = measure(f)
        # DiskMap.energies is E_beta (2.3) per iteration, whatever drove the iteration
        energies = [self.weights(beta, f)[1] if ratio else E]
        driven = [E]
        accepted = 0
        for _ in range(self.max_iter):
            try:
                new = _step(s, w, f, self.failures)
            except SolverError as exc:
                self.failures.append(str(exc))
                break
            w_new, E_new = measure(new)
            if not E_new <= E:
                break
            # the scale-free stretch energy's excess over 1 is what is left to minimise
            small = E - E_new <= self.energy_rtol * ((E_new - 1.0) if ratio else E)
            f, w, E = new, w_new, E_new
            energies.append(self.weights(beta, f)[1] if ratio else E)
            driven.append(E)
            accepted += 1
            if small:
                break
        if ratio:
            E = energies[-1]
            self.objective = tuple(driven)
        out = (f, E, accepted, tuple(energies))
        self.cache[beta] = out
        self.order.append(beta)
        if self.callback is not None:
            self.callback(GEvaluation(beta, E, accepted, tuple(energies)))
        return out

    def evaluations(self) -> tuple[GEvaluation, ...]:
        return tuple(GEvaluation(b, self.cache[b][1], self.cache[b][2], self.cache[b][3])
                     for b in self.order)


def _monotone_boundary(mesh: TriMesh, B: IndexArray, fb: np.ndarray) -> tuple[np.ndarray, int]:
    """Put the boundary points in cyclic order on the circle; return them and the count moved.

    Vertices whose angle is not between the running maximum before and the running
    minimum after them ("back-steps") are re-spaced by 3D arc length between their
    ordered neighbours. Falls back to arc length when the boundary does not wind once.
    """
    theta = np.unwrap(np.angle(fb))
    V = mesh.vertices
    seg = np.linalg.norm(V[np.roll(B, -1)] - V[B], axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])  # arc length, closing point at s[-1]
    closing = theta[0] + 2.0 * np.pi
    winding = (theta[-1] + np.angle(np.exp(1j * (theta[0] - theta[-1]))) - theta[0]) / (2 * np.pi)
    if abs(winding - 1.0) > 0.5:
        t = theta[0] + 2.0 * np.pi * s[:-1] / s[-1]
        return np.exp(1j * t), int(B.size)
    ext = np.concatenate([theta, [closing]])
    run_max = np.maximum.accumulate(ext)
    run_min = np.minimum.accumulate(ext[::-1])[::-1]
    prev_max = np.concatenate([[-np.inf], run_max[:-1]])
    next_min = np.concatenate([run_min[1:], [np.inf]])
    good = (ext > prev_max) & (ext < next_min)
    good[0] = good[-1] = True
    if good[:-1].all():
        return fb, 0
    gi = np.flatnonzero(good)
    t = np.interp(s, s[gi], ext[gi])[:-1]
    return np.exp(1j * t), int((~good[:-1]).sum())


def _tutte_clamp(system: DiskSystem, z: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, dict]:
    """Last resort: clamp negative weights near folds until the map is fold-free.

    Each round clamps the weights of every edge within k rings of a folded face to
    at least ``1e-3`` times the median positive weight and re-solves the interior.
    k doubles each round; the last round clamps every edge, which by the
    Tutte-Floater theorem (positive weights, boundary in cyclic order on a
    convex curve) yields a bijective map.
    """
    mesh = system.mesh
    F, E = mesh.faces, mesh.edges
    floor = 1e-3 * float(np.median(w[w > 0]))
    folds = count_folds(to_uv(z), F)
    rounds, clamped = 0, 0
    rings = 1
    while folds:
        bad_v = near_folds(mesh, to_uv(z), rings)
        hit = bad_v[E[:, 0]] | bad_v[E[:, 1]]
        if rounds >= 6:
            hit[:] = True
        w = np.where(hit, np.maximum(w, floor), w)
        clamped = int(np.count_nonzero(w == floor))
        z = _solve_interior_safe(system, w, z, [])
        folds = count_folds(to_uv(z), F)
        rounds += 1
        rings *= 2
        if rounds > 7:
            break
    return z, {"rounds": rounds, "clamped_edges": clamped, "folds_after": folds}


def _fold_free(system: DiskSystem, z: np.ndarray, w: np.ndarray, *, theta: float = 0.0
               ) -> tuple[np.ndarray, dict]:
    """Fold removal that keeps the map; the Tutte-Floater clamp only as the last resort.

    1. Boundary vertices out of cyclic order on the circle are re-spaced between
       their ordered neighbours (``path = "boundary"`` when that was all it took).
    2. ``path = "local"``: only the vertices within a few rings of the folded faces
       move, minimising an injectivity-barrier energy with the rest of the map
       fixed (`bemap.parameterization._refine.untangle`).
    3. ``path = "tutte"``: if folds remain, the interior is re-solved and negative
       weights are clamped (ever wider, finally everywhere), which by Tutte-Floater
       guarantees a bijective map.
    """
    mesh = system.mesh
    F = mesh.faces
    info: dict[str, Any] = {"folds_before": count_folds(to_uv(z), F)}
    fb, moved = _monotone_boundary(mesh, system.B, z[system.B])
    info["boundary_reordered"] = moved
    z = z.copy()
    z[system.B] = fb
    folds = count_folds(to_uv(z), F)
    path = "boundary" if moved else "none"
    if folds:
        z_local, local = untangle(mesh, z, system.is_b, theta=theta)
        info["local"] = local
        path = "local"
        if local["folds_after"] == 0:
            z, folds = z_local, 0
    if folds:
        failures: list[str] = []
        z = _solve_interior_safe(system, w, z, failures)
        if failures:
            info["solver_recovered"] = failures
        z, clamp = _tutte_clamp(system, z, w)
        info.update(clamp)
        folds = clamp["folds_after"]
        path = "tutte"
    info["path"] = path
    info["folds_after"] = folds
    return z, info


def _bem(mesh: TriMesh, *, beta: float | str, paper: bool, max_iter: int, xatol: float,
         mass_centre: str, boundary_init: str, backend: str, allow_ears: bool,
         method: str, energy_rtol: float = 0.0, refine: bool = False,
         callback: Callable[[GEvaluation], None] | None = None) -> DiskMap:
    t0 = time.perf_counter()
    boundary = require_disk(mesh)
    wc = require_well_conditioned(mesh, boundary, allow_ears=allow_ears)
    if wc.ears.size:
        warnings.warn(
            f"{wc.ears.size} boundary vertices have no interior neighbour (ears, outside the "
            f"paper's Definition 3.1), first: {wc.ears[:5].tolist()}; they are kept; remove "
            "them with --remove-ears (bemap.mesh.remove_ears) if they fold",
            NotWellConditionedWarning, stacklevel=3)
    system = DiskSystem(mesh, boundary, backend=backend)
    f0 = _initial(mesh, system, mass_centre=mass_centre, boundary_init=boundary_init)
    t1 = time.perf_counter()
    engine = _Engine(system, f0, max_iter=max_iter, energy_rtol=energy_rtol,
                     ratio=refine and beta == 1.0, callback=callback)
    near = max(_BOUND_TOL, 2.0 * xatol)  # fminbnd stops about xatol short of a bound
    info: dict[str, Any] = {"mode": "paper" if paper else "default",
                            "backend": system.backend, "ears": wc.ears.tolist()}
    if beta == "auto":
        if paper:  # MATLAB's fminbnd, as published
            res = minimize_scalar(lambda b: -engine.run(float(b))[1], bounds=(0.0, 1.0),
                                  method="bounded", options={"xatol": xatol})
            beta_v = float(res.x)
        else:
            beta_v, _ = maximise_scalar(lambda b: engine.run(b)[1], xatol=xatol)
            if beta_v < near or beta_v > 1.0 - near:
                # g looks monotone: walk on towards the bound with fminbnd's tolerance,
                # as --paper does (a few more evaluations, only in this case)
                lo, hi = (0.0, 2.0 * near) if beta_v < 0.5 else (1.0 - 2.0 * near, 1.0)
                res = minimize_scalar(lambda b: -engine.run(float(b))[1], bounds=(lo, hi),
                                      method="bounded", options={"xatol": 1e-4})
                if -float(res.fun) > engine.run(beta_v)[1]:
                    beta_v = float(res.x)
        if beta_v not in engine.cache:  # fminbnd returns an evaluated point; be safe
            engine.run(beta_v)
    else:
        beta_v = float(beta)
        if not 0.0 <= beta_v <= 1.0:
            raise ValueError(f"beta must be in [0, 1] or 'auto', got {beta!r}")
        engine.run(beta_v)
    z, E, iterations, energies = engine.run(beta_v)
    if engine.objective:
        info["objective"] = {"name": "E_S |M| / |f(M)|^2", "values": list(engine.objective)}
    if engine.failures:
        info["solver_recovered"] = engine.failures
        warnings.warn(f"a factorization of L_beta failed during the iteration "
                      f"({engine.failures[0]}); the last good map was kept",
                      NotWellConditionedWarning, stacklevel=3)
    if refine and beta_v == 0.0:
        folds_in = count_folds(to_uv(z), mesh.faces)
        z_b, solves = optimise_conformal_boundary(system, z)
        if count_folds(to_uv(z_b), mesh.faces) <= folds_in:
            z = z_b
        z, corr = conformal_correction(mesh, system, z, backend=backend)
        corr["boundary_solves"] = solves
        info["conformal_refinement"] = corr
        E = engine.weights(0.0, z)[1]
    t2 = time.perf_counter()
    if beta == "auto" and (beta_v < near or beta_v > 1.0 - near):
        stops = [ev.iterations for ev in engine.evaluations()]
        info["beta_at_bound"] = True
        msg = (f"beta* = {beta_v:.4f} is at a bound: g(beta) is monotone on [0, 1] "
               f"(iterations accepted per evaluation: {stops}); the surface is nearly "
               "developable, so one energy already controls both distortions. The map is "
               f"the {'conformal' if beta_v < 0.5 else 'equiareal'} end; pass --beta VALUE "
               "to choose a balance yourself")
        info["note"] = msg
        warnings.warn(msg, BetaAtBoundWarning, stacklevel=3)
    else:
        info["beta_at_bound"] = False
    folds = count_folds(to_uv(z), mesh.faces)
    info["folds_bem"] = folds
    if not paper and folds:
        w, _ = engine.weights(beta_v, z)
        # the barrier keeps the shape (MIPS) term for the conformal end, adds area for beta > 0
        before = map_measures(mesh, z)
        z, repair = _fold_free(system, z, w, theta=min(beta_v, 0.9))
        repair["measures_before"] = before
        repair["measures_after"] = map_measures(mesh, z)
        info["fold_repair"] = repair
        _, E = engine.weights(beta_v, z)
        folds = repair["folds_after"]
    if folds:
        warnings.warn(f"the {method} map has {folds} folded faces", FoldoverWarning,
                      stacklevel=3)
    t3 = time.perf_counter()
    info["factorizations"] = system.factorizations
    info["folds"] = folds
    bem = BEMReport(beta=beta_v, energy=float(E), iterations=iterations, energies=energies,
                    evaluations=engine.evaluations() if beta == "auto" else ())
    return DiskMap(mesh=mesh, uv=to_uv(z), boundary=boundary, method=method, bem=bem,
                   seconds={"initial": t1 - t0, "search": t2 - t1, "fold_repair": t3 - t2,
                            "total": t3 - t0},
                   info=info)


_DOC_PARAMS = """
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
"""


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
        If `beta` is outside [0, 1].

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
    >>> from bemap.shapes import bumpy_cap
    >>> result = balanced_disk_map(bumpy_cap(rings=8))
    >>> bool(np.allclose(np.linalg.norm(result.uv[result.boundary], axis=1), 1.0))
    True
    >>> 0.0 < result.beta < 1.0
    True
    """
    if xatol is None:
        xatol = 1e-4 if paper else 2e-3
    if energy_rtol is None:
        energy_rtol = 0.0
    return _bem(mesh, beta=beta, paper=paper, max_iter=max_iter, xatol=xatol,
                mass_centre=mass_centre, boundary_init=boundary_init, backend=backend,
                allow_ears=allow_ears, method="balanced", energy_rtol=energy_rtol,
                callback=callback)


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

    {params}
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

    Examples
    --------
    >>> from bemap.shapes import planar_disk
    >>> result = conformal_disk_map(planar_disk(rings=6))
    >>> result.beta
    0.0
    """
    return _bem(mesh, beta=0.0, paper=paper, max_iter=max_iter, xatol=1e-4,
                mass_centre=mass_centre, boundary_init=boundary_init, backend=backend,
                allow_ears=allow_ears, method="conformal",
                refine=(not paper) if refine is None else refine)


@register_method("equiareal")
def equiareal_disk_map(mesh: TriMesh, /, *, paper: bool = False, max_iter: int | None = None,
                       mass_centre: str = "vertex", boundary_init: str | None = None,
                       backend: str = "auto", allow_ears: bool = True,
                       energy_rtol: float | None = None) -> DiskMap:
    """Equiareal disk map: BEM with beta = 1 (stretch energy minimization).

    By default (``paper=False``) the iteration (2.7)-(2.10) starts from the
    arc-length boundary (as SEM does; the dipole start of (2.5) is nearly conformal
    and costs area accuracy at beta = 1), is driven by the scale-free stretch
    energy ``E_S |M| / |f(M)|^2`` (>= 1, = 1 exactly when equiareal) instead of
    the Frobenius-normalised one (which is not minimised by equiareal maps, see
    NOTES 6.7), and runs until a step removes less than `energy_rtol` of the
    energy's excess over 1, at most `max_iter` steps. Folds are removed locally.

    {params}
    energy_rtol : float, optional
        Default mode's stop rule (default 2e-3). Ignored with ``paper=True``.

    Notes
    -----
    ``max_iter`` defaults to 10 with ``paper=True`` and 60 otherwise;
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

    Examples
    --------
    >>> from bemap.shapes import bumpy_cap
    >>> equiareal_disk_map(bumpy_cap(rings=6)).beta
    1.0
    """
    if max_iter is None:
        max_iter = 10 if paper else 60
    if boundary_init is None:
        boundary_init = "dipole" if paper else "arclength"
    if energy_rtol is None or paper:
        energy_rtol = 0.0 if paper else 2e-3
    return _bem(mesh, beta=1.0, paper=paper, max_iter=max_iter, xatol=1e-4,
                mass_centre=mass_centre, boundary_init=boundary_init, backend=backend,
                allow_ears=allow_ears, method="equiareal", energy_rtol=energy_rtol,
                refine=not paper)


for _f in (conformal_disk_map, equiareal_disk_map):
    _f.__doc__ = (_f.__doc__ or "").replace("{params}", _DOC_PARAMS.strip("\n").lstrip())
