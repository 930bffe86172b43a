r"""The BEM engine (private kernel): the initial map (2.4)-(2.6) and g(beta) by (2.7)-(2.10).

`initial_map` builds the map every g(beta) evaluation starts from; `Engine.run`
evaluates :math:`g(\beta) = E_\beta` of the map the iteration reaches, caching
each beta. Inputs are validated by the public maps (`bemap.parameterization.maps`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from bemap._typing import FloatArray
from bemap.errors import SolverError
from bemap.mesh.core import TriMesh
from bemap.operators.laplacian import balanced_weights
from bemap.parameterization._registry import GEvaluation
from bemap.parameterization._system import DiskSystem, to_uv

__all__ = ["DAMPING", "DESCENT", "STOPS", "Engine", "Evaluation",
           "initial_disk_map", "initial_map", "loop_area", "solve_interior_safe"]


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


def loop_area(zb: np.ndarray) -> float:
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
    return to_uv(initial_map(mesh, system, mass_centre=mass_centre, boundary_init=boundary_init))


def initial_map(mesh: TriMesh, system: DiskSystem, *, mass_centre: str,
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
    if loop_area(zb) < 0:
        z = np.conj(z)
    return z


#: conformal shares tried, in turn, when L_beta(f) does not factor
REGULARISATION = (1e-6, 1e-3, 1e-1)


def regularised(system: DiskSystem, w: np.ndarray, eta: float) -> np.ndarray:
    """``w + eta (||w|| / ||L_D||) w_D``: a share eta of the conformal Laplacian."""
    return w + (eta * system.norm(w) / system.norm_d) * system.w_d


def regularised_retry(system: DiskSystem, w: np.ndarray,
                      solve: Callable[[np.ndarray], np.ndarray],
                      failures: list[str], *, what: str = "",
                      failed: str = "L_beta did not factor even with a 10 % share of the "
                                    "conformal Laplacian added") -> np.ndarray:
    """``solve(w)``, retried with ever larger shares of the conformal Laplacian.

    L_beta(f) is positive semidefinite for every f, but an image that collapses a
    region numerically (a deep narrow pit, whose harmonic image is exponentially
    small) makes it singular in floating point, and the Cholesky factorization
    meets a non-positive pivot. The solve is then retried with a small share of
    L_D added (positive definite on the interior); each failure is recorded in
    `failures` (`what` names the solve there), and `failed` is the `SolverError` when
    every share fails.
    """
    for eta in (0.0, *REGULARISATION):
        wt = w if eta == 0.0 else regularised(system, w, eta)
        try:
            out = solve(wt)
        except SolverError as exc:
            failures.append(f"{exc} ({what}conformal share {eta:g})")
            continue
        if np.isfinite(out).all():
            return out
        failures.append(f"a solve produced non-finite values (conformal share {eta:g})")
    raise SolverError(failed)


def fixed_point_step(system: DiskSystem, w: np.ndarray, f: np.ndarray, failures: list[str]
                     ) -> np.ndarray:
    """One iteration (2.7)-(2.10) with the weights `w` of L_beta(f) (`regularised_retry`)."""
    def solve(wt: np.ndarray) -> np.ndarray:
        new = f.copy()
        # (2.7): the boundary from the interior inverted in the unit circle, f / |f|^2
        new[system.B] = _normalise_boundary(system.solve_boundary(wt, f, invert=True))
        return system.solve_interior(wt, new)
    return regularised_retry(system, w, solve, failures)


def solve_interior_safe(system: DiskSystem, w: np.ndarray, z: np.ndarray,
                        failures: list[str]) -> np.ndarray:
    """`DiskSystem.solve_interior` through `regularised_retry`."""
    return regularised_retry(system, w, lambda wt: system.solve_interior(wt, z), failures)


#: step fractions tried, in turn, when a full step (2.7)-(2.10) raises the energy
DAMPING = (0.5, 0.25)
#: step lengths of the preconditioned gradient step (Armijo backtracking)
DESCENT = tuple(0.5 ** k for k in range(11))

#: why an evaluation stopped
STOPS = {
    "max_iter": "the iteration limit",
    "increase": "a step raised the energy (the paper's rule)",
    "converged": "a step lowered the energy by less than the tolerance",
    "stationary": "no step lowers the energy of the initial map: neither the iteration "
                  "(2.7)-(2.10), full or damped, nor a preconditioned gradient step (it is "
                  "a stationary point)",
    "solver": "a factorization failed",
}


@dataclass(frozen=True)
class Evaluation:
    """The map one g(beta) evaluation reached, and how."""

    beta: float
    map: np.ndarray
    energy: float
    iterations: int
    energies: tuple[float, ...]
    stop: str
    damped: int = 0
    descent: int = 0

    def report(self) -> GEvaluation:
        return GEvaluation(self.beta, self.energy, self.iterations, self.energies, self.stop,
                           self.damped, self.descent)


class Engine:
    """g(beta) evaluations on one mesh, sharing the factorization patterns.

    Each evaluation starts from the same initial map `f0` (so g is a function of
    beta alone, as fminbnd assumes) and iterates (2.7)-(2.10) at most `max_iter`
    times, stopping at the first step that raises the energy (``stop="increase"``),
    as published. That rule is kept once the iteration has moved, but it must not
    return the initial map unexamined, as it did on fan-filled scans for every beta:
    with ``paper=False`` a first step that raises the energy is damped
    (`DAMPING`), and if no damped step lowers it either, the initial map is left
    by a gradient step of E_beta on the interior, preconditioned by the interior
    factor at hand (a descent direction, one solve), with Armijo backtracking; the
    iteration then resumes from there. The initial map is returned only when not
    even the shortest such step lowers its energy (``"stationary"``). An
    evaluation also ends when a step lowers the energy by at most `energy_rtol`
    of it (``"converged"``) or at `max_iter`.
    """

    def __init__(self, system: DiskSystem, f0: np.ndarray, *, max_iter: int,
                 energy_rtol: float = 0.0, ratio: bool = False, paper: bool = False,
                 callback: Callable[[GEvaluation], None] | None = None) -> None:
        self.sys = system
        self.ratio = ratio
        self.paper = paper
        self.surface_area = 0.5 * float(system.mesh.double_areas.sum())
        self.energy_rtol = energy_rtol
        self.callback = callback
        self.f0 = f0
        self.max_iter = max_iter
        self.cache: dict[float, Evaluation] = {}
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
        area = loop_area(z[s.B])
        return ws, 0.5 * float(np.einsum("e,e->", ws, sq)) * self.surface_area / area ** 2

    def _damped(self, f: np.ndarray, new: np.ndarray, E: float,
                measure: Callable[[np.ndarray], tuple[np.ndarray, float]]
                ) -> tuple[np.ndarray, np.ndarray, float] | None:
        """The first map ``f + t (new - f)``, t in `DAMPING`, boundary back on the circle,
        whose energy is below `E`; None if there is none."""
        B = self.sys.B
        d = new - f
        for t in DAMPING:
            cand = f + t * d
            cand[B] = _normalise_boundary(cand[B])
            w_c, E_c = measure(cand)
            if E_c < E:
                return cand, w_c, E_c
        return None

    def _descent(self, beta: float, f: np.ndarray, w: np.ndarray, E: float, ratio: bool,
                 measure: Callable[[np.ndarray], tuple[np.ndarray, float]]
                 ) -> tuple[np.ndarray, np.ndarray, float] | None:
        """A gradient step on the interior, preconditioned by the interior factor at hand
        (an SPD L_beta, so it is a descent direction), with Armijo backtracking;
        None when not even the shortest step lowers the energy (f is stationary)."""
        s = self.sys
        G = s.energy_gradient_weights(beta, f, ratio=ratio)
        grad = 2.0 * s.apply(G, f)
        if ratio:  # the scale-free stretch energy: E_S |M| / |f(M)|^2, |f(M)| fixed here
            grad *= self.surface_area / loop_area(f[s.B]) ** 2
        grad[s.B] = 0.0
        d = -s.precondition(grad, w)
        d[s.B] = 0.0
        slope = float(np.real(np.vdot(grad, d)))
        if not slope < 0.0:
            return None
        for t in DESCENT:
            cand = f + t * d
            w_c, E_c = measure(cand)
            if E_c <= E + 1e-4 * t * slope and E_c < E:
                return cand, w_c, E_c
        return None

    def run(self, beta: float) -> Evaluation:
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
        accepted = damped = descent = 0
        stop = "max_iter"
        iterate = True  # (2.7)-(2.10) until it stops lowering the energy, then gradient steps
        for _ in range(self.max_iter):
            rtol = self.energy_rtol
            if iterate:
                try:
                    new = fixed_point_step(s, w, f, self.failures)
                except SolverError as exc:
                    self.failures.append(str(exc))
                    stop = "solver"
                    break
                w_new, E_new = measure(new)
                found: tuple[np.ndarray, np.ndarray, float] | None = (new, w_new, E_new)
                if not E_new <= E:
                    if self.paper or accepted:
                        # the published stop: after the iteration has moved, a rise is where
                        # its truncation lands (damping on would move beta* by up to 0.06
                        # and the balanced maps by up to 70 % on the scans, docs/algorithm.md)
                        stop = "increase"
                        break
                    found = self._damped(f, new, E, measure)
                    if found is not None:
                        damped += 1
                    else:
                        iterate = False
            if not iterate:  # the start map, where the iteration cannot lower the energy
                found = self._descent(beta, f, w, E, ratio, measure)
                if found is None:
                    stop = "stationary"
                    break
                descent += 1
                iterate = True
            assert found is not None
            new, w_new, E_new = found
            # the scale-free stretch energy's excess over 1 is what is left to minimise
            small = E - E_new <= rtol * ((E_new - 1.0) if ratio else E)
            f, w, E = new, w_new, E_new
            energies.append(self.weights(beta, f)[1] if ratio else E)
            driven.append(E)
            accepted += 1
            if small:
                stop = "converged"
                break
        if ratio:
            E = energies[-1]
            self.objective = tuple(driven)
        out = Evaluation(beta, f, E, accepted, tuple(energies), stop, damped, descent)
        self.cache[beta] = out
        self.order.append(beta)
        if self.callback is not None:
            self.callback(out.report())
        return out

    def evaluations(self) -> tuple[GEvaluation, ...]:
        return tuple(self.cache[b].report() for b in self.order)
