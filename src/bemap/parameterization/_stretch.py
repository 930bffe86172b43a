r"""The equiareal map finished by preconditioned L-BFGS (private kernel of the default mode).

The default equiareal map minimises the scale-free stretch energy

.. math:: R(f) = E_S(f)\,|M| / |f(M)|^2 \ge 1, \qquad E_S = \tfrac12 \sum_\tau |f(\tau)|^2/|\tau|,

which is 1 exactly when the map is equiareal. The fixed-point iteration (2.7)-(2.10) at
beta = 1 gets there fast at first and then slowly: on the Lion its excess R - 1 falls
from 0.98 to 5e-4 in 10 steps, and only to 2.8e-4 in the next 50, each a factorization.
`minimise_stretch` takes over after a few such steps and runs L-BFGS on the interior
positions and the boundary angles together, with the exact gradient (E_S is a quadratic
form in the squared image edge lengths: grad E_S = 2 L_S f, K being symmetric, see
`DiskSystem._stretch_matrix`) and the inverse of L_S at the start map as its
preconditioner (one factorization; each step costs one back-substitution and no new
factorization). The boundary stays on the unit circle by construction.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bemap.errors import SolverError
from bemap.operators.geometry import count_folds
from bemap.parameterization._engine import (
    Engine,
    fixed_point_step,
    loop_area,
    regularised_retry,
)
from bemap.parameterization._system import DiskSystem, to_uv

__all__ = ["POLISH_ITER", "finish_equiareal", "minimise_stretch"]

#: L-BFGS pairs kept
MEMORY = 10


class _Stretch:
    """R and its gradient over x = (Re f_I, Im f_I, theta_B)."""

    def __init__(self, system: DiskSystem, surface_area: float) -> None:
        self.s = system
        self.kI = system.I.size
        self.area = surface_area
        self.evaluations = 0
        self._last: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # x, sq, ws

    def pack(self, z: np.ndarray) -> np.ndarray:
        s = self.s
        return np.concatenate([z[s.I].real, z[s.I].imag, np.unwrap(np.angle(z[s.B]))])

    def unpack(self, x: np.ndarray) -> np.ndarray:
        s, k = self.s, self.kI
        z = np.empty(s.n, dtype=np.complex128)
        z[s.I] = x[:k] + 1j * x[k:2 * k]
        z[s.B] = np.exp(1j * x[2 * k:])
        return z

    def e_beta(self, x: np.ndarray) -> float:
        """E_1 = E_S / ||L_S||_F at x, the energy (2.3) that `DiskMap.energies` reports
        (from the image edges of the last evaluation when that was at x)."""
        if self._last is not None and self._last[0] is x:
            _, sq, ws = self._last
        else:
            z = self.unpack(x)
            sq = self.s.edge_sq(z)
            ws = self.s.stretch_weights(z, sq)
        return 0.5 * float(np.dot(ws, sq)) / self.s.norm(ws)

    def __call__(self, x: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """R(x), its gradient, and L_S's weights at x."""
        self.evaluations += 1
        s, k = self.s, self.kI
        z = self.unpack(x)
        D, DT = s.difference
        du, dv = D @ np.ascontiguousarray(z.real), D @ np.ascontiguousarray(z.imag)
        sq = du * du + dv * dv  # the image edges, once for the energy and the gradient
        ws = s.stretch_weights(z, sq)
        self._last = (x, sq, ws)
        es = 0.5 * float(np.dot(ws, sq))
        theta = x[2 * k:]
        step = np.roll(theta, -1) - theta
        a = 0.5 * float(np.sum(np.sin(step)))  # the image area, the boundary polygon's
        da = 0.5 * (np.cos(np.roll(step, 1)) - np.cos(step))
        G = 2.0 * ws   # dE_S / dsq = K sq (K symmetric): the gradient is 2 L_S z
        gz = DT @ (G * du) + 1j * (DT @ (G * dv))
        gb = np.real(np.conj(gz[s.B]) * 1j * z[s.B])
        scale = self.area / a ** 2
        g = np.concatenate([gz[s.I].real, gz[s.I].imag, gb]) * scale
        g[2 * k:] -= (2.0 * es * scale / a) * da
        return es * scale, g, ws


def minimise_stretch(system: DiskSystem, z: np.ndarray, w: np.ndarray, surface_area: float,
                     *, max_iter: int = 30, rtol: float = 2e-3,
                     failures: list[str] | None = None, guard: bool | None = None
                     ) -> tuple[np.ndarray, dict[str, Any]]:
    """Lower the scale-free stretch energy of `z` by preconditioned L-BFGS.

    Parameters
    ----------
    system : DiskSystem
    z : (n,) complex array
        Start map, boundary on the unit circle.
    w : (e,) float array
        L_S's weights at `z` (their interior block, factored, is the preconditioner).
    surface_area : float
        |M|.
    max_iter : int
        L-BFGS steps.
    rtol : float
        Stop once a step removes less than this fraction of the excess R - 1.
    guard : bool, optional
        Take no step that folds more faces than `z` has. Default: when `z` is folded.

    Returns
    -------
    z : (n,) complex array
        The map; its boundary on the unit circle.
    info : dict
        ``iterations``, ``evaluations``, ``excess_before``, ``excess_after``, ``stop``
        and ``energies`` (R per step, the start first).
    """
    s = system
    F = s.mesh.faces
    folds = count_folds(to_uv(z), F) if guard is not False else 0
    guard = bool(folds) if guard is None else guard
    fun = _Stretch(s, surface_area)
    x = fun.pack(z)
    R, g, _ = fun(x)
    k = fun.kI
    # the preconditioner: grad R ~ 2 |M| / A^2 L_S f, so its inverse scaled by that factor;
    # a boundary angle moves its vertex along the circle, whose stiffness is its degree
    w = _factor_preconditioner(s, w, [] if failures is None else failures)
    scale = 2.0 * surface_area / loop_area(z[s.B]) ** 2
    deg_b = np.maximum(s.degree(w)[s.B], 1e-300)

    def precondition(v: np.ndarray) -> np.ndarray:
        out = np.empty_like(v)
        full = np.zeros(s.n, dtype=np.complex128)
        full[s.I] = v[:k] + 1j * v[k:2 * k]
        y = s.precondition(full, w)[s.I] / scale
        out[:k], out[k:2 * k] = y.real, y.imag
        out[2 * k:] = v[2 * k:] / (scale * deg_b)
        return out

    memory = _Memory()
    energies = [R]
    e_beta: list[float] = []
    stop = "max_iter"
    it = 0
    for it in range(1, max_iter + 1):
        d = -memory.apply(g, precondition)
        slope = float(np.dot(g, d))
        if not slope < 0.0:  # curvature pairs gone stale: restart from the preconditioner
            memory.clear()
            d = -precondition(g)
            slope = float(np.dot(g, d))
            if not slope < 0.0:
                stop = "stationary"
                it -= 1
                break
        xn, Rn, gn = _line_search(fun, x, d, R, slope, F, folds if guard else None)
        if not np.isfinite(Rn):
            stop = "stationary"
            it -= 1
            break
        memory.add(xn - x, gn - g)
        small = R - Rn <= rtol * (Rn - 1.0)
        x, R, g = xn, Rn, gn
        energies.append(R)
        e_beta.append(fun.e_beta(x))
        if small:
            stop = "converged"
            break
    out = fun.unpack(x)
    return out, {"iterations": it, "evaluations": fun.evaluations,
                 "excess_before": energies[0] - 1.0, "excess_after": R - 1.0, "stop": stop,
                 "energies": energies, "e_beta": e_beta}


def _line_search(fun: _Stretch, x: np.ndarray, d: np.ndarray, R: float, slope: float,
                 F: np.ndarray, folds: int | None
                 ) -> tuple[np.ndarray, float, np.ndarray]:
    """Backtrack along `d` to Armijo's condition; with `folds`, also to no more folded
    faces than that. The point, R there (inf: no step found) and its gradient.

    R sees squared areas, so a step can pass a triangle through zero area; from a
    fold-free map the fold check is left out: it costs a fold count per trial and
    shortened steps that fold only on the way (camel_head: area SD 0.0083 -> 0.0128); a
    map that ends folded is replaced by the fixed-point one (`finish_equiareal`).
    """
    t = 1.0
    while True:
        xn = x + t * d
        Rn, gn, _ = fun(xn)
        if (np.isfinite(Rn) and Rn <= R + 1e-4 * t * slope
                and (folds is None or count_folds(to_uv(fun.unpack(xn)), F) <= folds)):
            return xn, Rn, gn
        t *= 0.5
        if t < 1e-10:
            return xn, np.inf, gn


class _Memory:
    """L-BFGS's last `MEMORY` curvature pairs and the two-loop recursion over them."""

    def __init__(self) -> None:
        self.S: list[np.ndarray] = []
        self.Y: list[np.ndarray] = []
        self.RHO: list[float] = []

    def add(self, sv: np.ndarray, yv: np.ndarray) -> None:
        """Keep the pair (step, gradient change) when its curvature is positive."""
        sy = float(np.dot(sv, yv))
        if sy > 1e-12 * float(np.linalg.norm(sv)) * float(np.linalg.norm(yv)):
            self.S.append(sv)
            self.Y.append(yv)
            self.RHO.append(1.0 / sy)
            del self.S[:-MEMORY], self.Y[:-MEMORY], self.RHO[:-MEMORY]

    def clear(self) -> None:
        self.S.clear()
        self.Y.clear()
        self.RHO.clear()

    def apply(self, g: np.ndarray, precondition: Any) -> np.ndarray:
        """The inverse Hessian estimate times `g`, `precondition` its initial guess."""
        q = g.copy()
        alphas = []
        for sv, yv, rho in zip(reversed(self.S), reversed(self.Y), reversed(self.RHO),
                               strict=True):
            a = rho * float(np.dot(sv, q))
            alphas.append(a)
            q -= a * yv
        r = precondition(q)
        for sv, yv, rho, a in zip(self.S, self.Y, self.RHO, reversed(alphas), strict=True):
            r += (a - rho * float(np.dot(yv, r))) * sv
        return r


def _factor_preconditioner(s: DiskSystem, w: np.ndarray, failures: list[str]) -> np.ndarray:
    """Factor L_S's interior block, or, when it is numerically singular (a deep pit), that
    of L_S plus a small share of L_D (a preconditioner need not be exact); the weights used."""
    def factor(wt: np.ndarray) -> np.ndarray:
        s.interior.factor(wt, s.degree(wt))
        return wt
    return regularised_retry(s, w, factor, failures, what="L-BFGS preconditioner, ",
                             failed="L_S did not factor even with a 10 % share of the "
                                    "conformal Laplacian")


#: fixed-point steps (2.7)-(2.10) after the L-BFGS steps: each solves the exact harmonic
#: problem of L_S, which evens out the small local area errors L-BFGS leaves (human_face:
#: area SD 0.0096 after 30 L-BFGS steps, 0.0059 after three more of these)
POLISH_ITER = 3


def finish_equiareal(engine: Engine, z: np.ndarray, *, lbfgs_iter: int, fallback_iter: int,
                     rtol: float) -> tuple[np.ndarray, dict[str, Any]]:
    """The default equiareal map after the first fixed-point steps: L-BFGS, then a polish.

    ``info["energies"]`` is R at the start and after each step that followed (L-BFGS,
    polish, or the fixed-point steps of a fallback).

    If the result folds any face (the stretch energy sees squared areas, so L-BFGS can
    flip triangles: on david_head_open it left 16 where the fixed-point iteration left
    5, and the repaired map's area SD was 18 % higher), the fixed-point iteration goes
    on from `z` instead, at most `fallback_iter` more steps (what the equiareal map did
    before the L-BFGS stage). When `z` itself is folded (the thin limbs of a crowded
    shape) and L-BFGS folded more, it is run again taking no step that folds more faces
    than `z` has (``info["guarded"]``), and of the two maps the one with the lower
    stretch energy is kept (``info["fallback"]``;
    the other's folds and excess in ``fallback_declined``): on a branching tree the
    area SD falls from 0.41 to 0.09.
    """
    s = engine.sys
    F = s.mesh.faces
    folds_in = count_folds(to_uv(z), F)
    ws, _ = engine.stretch_ratio(z)
    out, info = minimise_stretch(s, z, ws, engine.surface_area, max_iter=lbfgs_iter, rtol=0.0,
                                 failures=engine.failures, guard=False)
    folds_lbfgs = count_folds(to_uv(out), F)
    if folds_in and folds_lbfgs > folds_in:
        # from a folded start (thin limbs) it folded more: again, taking no step that adds
        # a fold (the check costs a fold count per trial, so only where it is needed)
        out, info = minimise_stretch(s, z, ws, engine.surface_area, max_iter=lbfgs_iter,
                                     rtol=0.0, failures=engine.failures, guard=True)
        info["guarded"] = True
        folds_lbfgs = count_folds(to_uv(out), F)
    polished = 0
    w, R = engine.stretch_ratio(out)
    for _ in range(POLISH_ITER):
        try:
            new = fixed_point_step(s, w, out, engine.failures)
        except SolverError as exc:
            engine.failures.append(str(exc))
            break
        w_new, R_new = engine.stretch_ratio(new)
        if not R_new <= R or (folds_in and count_folds(to_uv(new), F) > folds_lbfgs):
            break
        out, w, R, polished = new, w_new, R_new, polished + 1
        info["e_beta"].append(engine.weights(1.0, out)[1])
        info["energies"].append(R)
    info["polish_steps"] = polished
    info["excess_after"] = R - 1.0
    info["folds_before"] = folds_in
    info["folds_after"] = count_folds(to_uv(out), F)
    info["fallback"] = info["folds_after"] > 0
    if info["fallback"]:
        more = Engine(s, z, max_iter=fallback_iter, energy_rtol=rtol, ratio=True,
                      paper=False)
        ev = more.run(1.0)
        # from a folded start (the thin limbs of crowded shapes) the stage's map stays
        # when its energy is the lower one: its steps never add a fold to that start
        if folds_in and more.objective[-1] >= R:
            info["fallback"] = False
            info["fallback_declined"] = {"folds": count_folds(to_uv(ev.map), F),
                                         "excess": more.objective[-1] - 1.0}
            return out, info
        out = ev.map
        info["fallback_steps"] = ev.iterations
        info["fallback_stop"] = ev.stop
        info["e_beta"] = list(ev.energies[1:])
        info["energies"] = list(more.objective)
        info["excess_after"] = engine.stretch_ratio(out)[1] - 1.0
    return out, info
