r"""The BEM engine (private kernel): the initial map (2.4)-(2.6) and g(beta) by (2.7)-(2.10).

`initial_map` builds the map every g(beta) evaluation starts from; `Engine.run`
evaluates :math:`g(\beta) = E_\beta` of the map the iteration reaches, caching
each beta. Inputs are validated by the public maps (`bemap.parameterization.maps`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from bemap._typing import FloatArray
from bemap.errors import SolverError
from bemap.mesh.core import TriMesh
from bemap.operators.laplacian import balanced_weights
from bemap.parameterization._registry import GEvaluation
from bemap.parameterization._system import DiskSystem, to_uv

__all__ = ["Engine", "initial_disk_map", "initial_map", "loop_area", "solve_interior_safe"]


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


def solve_interior_safe(system: DiskSystem, w: np.ndarray, z: np.ndarray,
                         failures: list[str]) -> np.ndarray:
    """`DiskSystem.solve_interior` through `_regularised_retry`."""
    return _regularised_retry(system, w, lambda wt: system.solve_interior(wt, z), failures)


class Engine:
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
        area = loop_area(z[s.B])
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

