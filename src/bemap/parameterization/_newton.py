r"""Newton finishers: lower the angle or area distortion of a fold-free map, fold-free.

Projected Newton on a scale-free distortion energy (MIPS for angles, Garanzha et al.'s
barrier at theta = 1 for areas; `bemap.parameterization._barrier`) over the vertices
that may move, with the per-face PSD-projected Hessian on one symbolic analysis and a
line search that backtracks, or doubles the full step while the energy falls. The
energies weigh every face alike, whatever its image area, so they keep pulling on faces
that the conformal and stretch energies (which weigh a face by its image area) no
longer see: a limb that a conformal map shrinks below what double precision resolves
keeps representable triangles, its distortion going into area, which MIPS does not see
(the crowded shapes of ``docs/accuracy.md``). Not fold repair: the start is fold-free
and so is every step.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bemap.errors import SolverError
from bemap.mesh.core import TriMesh
from bemap.operators.geometry import corner_angles, signed_areas, vertex_area_ratios
from bemap.parameterization._barrier import (
    NewtonSystem,
    barrier_terms,
    chain_hessian,
    jacobian_dofs,
    reference_inverse,
)
from bemap.parameterization._system import to_uv

__all__ = ["minimise_mips"]


def minimise_mips(mesh: TriMesh, z: np.ndarray, fixed: np.ndarray, *, max_iter: int = 60,
                  rtol: float = 1e-4, backend: str = "auto", measure: str = "angle",
                  patience: int | None = None) -> tuple[np.ndarray, dict[str, Any]]:
    r"""Lower the angle (or area) distortion of a fold-free map, keeping it fold-free.

    The energy is MIPS, :math:`\frac1m \sum_f \mathrm{tr}(J_f^T J_f) / \det J_f` (the
    same weight for every face, as in the angle mean (4.1)), or with ``measure="area"``
    :math:`\sum_f |\tau_f| (\det J_f + 1 / \det J_f) / |M|` with ``J_f`` scaled so that
    ``det J_f = 1`` where a face keeps its share of the area; over the faces that touch a
    free vertex, the line search taking no step through a zero-area face.

    Parameters
    ----------
    mesh : TriMesh
    z : (n,) complex array
        A fold-free map.
    fixed : (n,) bool array
        Vertices that do not move (the boundary, at least).
    max_iter : int
        Newton steps.
    rtol : float
        Stop once a step lowers the energy by less than this fraction of it.
    backend : str
        Sparse backend for the Newton systems.
    measure : {"angle", "area"}
        The distortion lowered.
    patience : int, optional
        Also stop when that many steps have not lowered the measure below its best
        (``stop="no_progress"``): a face shrunk by e^-k grows by about half per step, so
        a limb crushed far below that takes more steps than it is worth.

    Returns
    -------
    z : (n,) complex array
        The iterate with the lowest angle-difference mean (the start included).
    info : dict
        ``iterations``, ``stop`` ("converged", "max_iter", "no_progress" or
        "stationary": no step along the Newton direction lowers the energy), ``energy_before`` and
        ``energy_after`` (the moving faces' share of the mean), ``angle_mean_before``
        and ``angle_mean_after`` (degrees, whole mesh; ``area_sd_before`` and
        ``area_sd_after`` with ``measure="area"``), ``best_iteration``,
        ``moved_vertices``.
    """
    if measure not in ("angle", "area"):
        raise ValueError(f"measure must be 'angle' or 'area', got {measure!r}")
    name = "angle_mean" if measure == "angle" else "area_sd"
    if fixed.all():   # nothing may move
        return z.copy(), {"iterations": 0, "stop": "stationary", "best_iteration": 0,
                          "moved_vertices": 0}
    faces = np.flatnonzero((~fixed[mesh.faces]).any(axis=1))
    F = mesh.faces[faces]
    R = reference_inverse(mesh, faces)
    idx = np.flatnonzero(~fixed)
    where = np.full(mesh.n_vertices, -1)
    where[idx] = np.arange(idx.size)
    k2 = 2 * idx.size
    Mj, dof = jacobian_dofs(F, R, ~fixed, where)
    hessian = NewtonSystem(dof, k2, backend)
    m = mesh.n_faces
    X = to_uv(z).copy()
    theta = 0.0 if measure == "angle" else 1.0
    weight, scale, rest = _measure_terms(mesh, faces, X, measure)
    R, Mj = R * scale, Mj * scale
    A3 = mesh.corner_angles[faces]

    def evaluate(x: np.ndarray, with_hessian: bool
                 ) -> tuple[float, np.ndarray, np.ndarray | None]:
        X[idx] = x.reshape(-1, 2)
        P = np.stack([X[F[:, 1]] - X[F[:, 0]], X[F[:, 2]] - X[F[:, 0]]], axis=-1)
        J = P @ R
        if not (J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0] > 0.0).all():
            return np.inf, np.zeros(0), None
        e, g, H = barrier_terms(J, theta, 0.0, with_hessian)   # eps = 0: no regularisation
        gx = np.einsum("fjc,fj->fc", Mj, g * np.reshape(weight, (-1, 1)))
        grad = np.bincount(dof[hessian.ok], gx[hessian.ok], k2)
        vals = None
        if H is not None:
            vals = hessian.values(chain_hessian(Mj, H * np.reshape(weight, (-1, 1, 1))))
        return float(np.sum(e * weight)), grad, vals

    def score(x: np.ndarray) -> float:
        X[idx] = x.reshape(-1, 2)
        if measure == "area":
            return float(vertex_area_ratios(mesh.vertices, mesh.faces, X).std(ddof=1))
        return float(np.degrees((rest + np.abs(A3 - corner_angles(X, F)).sum()) / (3 * m)))

    best_x, run = _newton(evaluate, score, hessian, X[idx].ravel().copy(), max_iter=max_iter,
                          rtol=rtol, patience=patience)
    X[idx] = best_x.reshape(-1, 2)
    return X[:, 0] + 1j * X[:, 1], {
        "iterations": run["iterations"], "stop": run["stop"],
        "energy_before": run["energy_before"], "energy_after": run["energy_after"],
        f"{name}_before": run["score_before"], f"{name}_after": run["score_after"],
        "best_iteration": run["best_iteration"], "moved_vertices": int(idx.size)}


def _newton(evaluate: Any, score: Any, hessian: NewtonSystem, x: np.ndarray, *, max_iter: int,
            rtol: float, patience: int | None) -> tuple[np.ndarray, dict[str, Any]]:
    """Newton steps from `x` on ``evaluate(x, hessian) -> (E, grad, Hessian values)``,
    keeping the iterate of lowest ``score(x)``; that iterate and how the run went."""
    E, g, vals = evaluate(x, True)
    E0 = E
    best_x, best_a = x.copy(), score(x)
    a0, best_it = best_a, 0
    stop, it = "max_iter", 0
    for it in range(1, max_iter + 1):
        assert vals is not None
        try:
            step = hessian.newton_step(vals, g)
        except SolverError:
            stop, it = "stationary", it - 1
            break
        slope = float(np.dot(g, step))
        t, E_new = _line_search(lambda y: evaluate(y, False)[0], x, step, E, slope)
        if not slope < 0.0 or t <= _T_MIN:
            stop, it = "stationary", it - 1
            break
        x = x + t * step
        small = E - E_new <= rtol * E_new
        E, g, vals = evaluate(x, True)
        a = score(x)
        if a < best_a:
            best_x, best_a, best_it = x.copy(), a, it
        if small:
            stop = "converged"
            break
        if patience is not None and it - best_it >= patience:
            stop = "no_progress"
            break
    return best_x, {"iterations": it, "stop": stop, "energy_before": E0, "energy_after": E,
                    "score_before": a0, "score_after": best_a, "best_iteration": best_it}


def _measure_terms(mesh: TriMesh, faces: np.ndarray, X: np.ndarray, measure: str
                   ) -> tuple[float | np.ndarray, float, float]:
    """The faces' weights in the energy, the Jacobians' scale, and the fixed faces' share
    of the angle mean (0 for ``measure="area"``)."""
    if measure == "area":
        a3 = mesh.double_areas
        # det J = 1 where a face keeps its share of the image area (the boundary is fixed)
        scale = np.sqrt(a3.sum() / np.abs(signed_areas(X, mesh.faces)).sum() / 2.0)
        return (a3 / a3.sum())[faces], float(scale), 0.0
    rest = float(np.abs(np.delete(mesh.corner_angles, faces, axis=0)
                        - corner_angles(X, np.delete(mesh.faces, faces, axis=0))).sum())
    return 1.0 / mesh.n_faces, 1.0, rest


#: the line search's smallest step, its Armijo constant and its longest doubled step
_T_MIN, _ARMIJO, _T_MAX = 1e-8, 1e-4, 1024.0


def _line_search(energy: Any, x: np.ndarray, step: np.ndarray, E: float, slope: float
                 ) -> tuple[float, float]:
    """The step length `t` along `step` and the energy there: backtracking to Armijo's
    condition; from a full step that holds, doubling while the energy falls (a crushed
    face's term 1/det falls all along the step, and Newton's full step only grows it by
    half). ``t <= _T_MIN``: no step lowers the energy."""
    t = 1.0
    E_new = E
    while t > _T_MIN:
        E_new = energy(x + t * step)
        if E_new <= E + _ARMIJO * t * slope:
            break
        t *= 0.5
    if not slope < 0.0 or t <= _T_MIN:
        return t, E_new
    if t == 1.0:
        while t < _T_MAX:
            E_try = energy(x + 2.0 * t * step)
            if not E_try < E_new:
                break
            t, E_new = 2.0 * t, E_try
    return t, E_new
