r"""Fold repair that keeps the map (private kernel of the default mode).

The published algorithm leaves folds on non-Delaunay scans. `fold_free` removes
them in three steps, the cheapest first:

1. boundary vertices out of cyclic order are re-spaced (`monotone_boundary`);
2. only the vertices near the folds move, minimising an injectivity barrier
   (`untangle`: the regularised MIPS / area energy of Garanzha et al., "Foldover-free
   maps in 50 lines of code", 2021) with everything else fixed;
3. the last resort, `tutte_clamp`: negative weights near the folds are clamped, ever
   wider, which by the Tutte-Floater theorem gives a bijective map.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bemap._typing import IndexArray
from bemap.errors import SolverError
from bemap.mesh.core import TriMesh
from bemap.operators.geometry import (
    count_folds,
    fold_faces,
)
from bemap.parameterization._barrier import (
    NewtonSystem,
    barrier_terms,
    chain_hessian,
    jacobian_dofs,
    reference_inverse,
)
from bemap.parameterization._engine import solve_interior_safe
from bemap.parameterization._system import DiskSystem, to_uv

__all__ = ["fold_free", "grow_rings", "monotone_boundary", "near_folds", "tutte_clamp",
           "untangle"]

# The untangling schedule (Garanzha et al. 2021, with the settings that hold on the scans)
_NEWTON_STEPS = 8          # Newton steps at one barrier eps before eps is shrunk
_HOPELESS_AFTER = 20       # rounds after which a worst det that has not halved gives up
_MIN_STEP = 1e-6           # backtracking stops below this step fraction
_ARMIJO = 1e-4             # sufficient-decrease constant of the line search
_SETTLED = 1e-9            # relative energy drop at which one eps is done
_EPS_DONE = 1e-4           # eps below which a fold-free region is finished
_EPS_START = 1e-3          # the smallest starting eps
_EPS_FLOOR = 1e-12         # eps never shrinks below this


def monotone_boundary(mesh: TriMesh, B: IndexArray, fb: np.ndarray) -> tuple[np.ndarray, int]:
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


def tutte_clamp(system: DiskSystem, z: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, dict]:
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
        z = solve_interior_safe(system, w, z, [])
        folds = count_folds(to_uv(z), F)
        rounds += 1
        rings *= 2
        if rounds > 7:
            break
    return z, {"rounds": rounds, "clamped_edges": clamped, "folds_after": folds}


def fold_free(system: DiskSystem, z: np.ndarray, w: np.ndarray, *, theta: float = 0.0
               ) -> tuple[np.ndarray, dict]:
    """Fold removal that keeps the map; the Tutte-Floater clamp only as the last resort.

    1. Boundary vertices out of cyclic order on the circle are re-spaced between
       their ordered neighbours (``path = "boundary"`` when that was all it took).
    2. ``path = "local"``: only the vertices within a few rings of the folded faces
       move, minimising an injectivity-barrier energy with the rest of the map
       fixed (`untangle`).
    3. ``path = "tutte"``: if folds remain, the interior is re-solved and negative
       weights are clamped (ever wider, finally everywhere), which by Tutte-Floater
       guarantees a bijective map.
    """
    mesh = system.mesh
    F = mesh.faces
    info: dict[str, Any] = {"folds_before": count_folds(to_uv(z), F)}
    fb, moved = monotone_boundary(mesh, system.B, z[system.B])
    info["boundary_reordered"] = moved
    z = z.copy()
    z[system.B] = fb
    folds = count_folds(to_uv(z), F)
    path = "boundary" if moved else "none"
    if folds:
        z_local, local = untangle(mesh, z, system.is_b, theta=theta, backend=system.backend)
        info["local"] = local
        path = "local"
        if local["folds_after"] == 0:
            z, folds = z_local, 0
    if folds:
        failures: list[str] = []
        z = solve_interior_safe(system, w, z, failures)
        if failures:
            info["solver_recovered"] = failures
        z, clamp = tutte_clamp(system, z, w)
        info.update(clamp)
        folds = clamp["folds_after"]
        path = "tutte"
    info["path"] = path
    info["folds_after"] = folds
    return z, info






def grow_rings(mesh: TriMesh, region: np.ndarray, rings: int) -> np.ndarray:
    """(n,) bool: `region` and the vertices within `rings` rings of it (one ring per pass,
    vectorised over the edges; `region` is grown in place)."""
    E = mesh.edges
    for _ in range(rings):
        hit = region[E[:, 0]] | region[E[:, 1]]
        region[E[hit].ravel()] = True
    return region


def _untangle_region(mesh: TriMesh, uv: np.ndarray, free: np.ndarray, theta: float,
                     Rinv_all: np.ndarray, backend: str, max_rounds: int = 40) -> np.ndarray:
    """Move the `free` vertices of `uv` to remove folds; everything else is fixed.

    Projected Newton on the barrier energy (sparse Hessian, per-face PSD projection,
    backtracking line search), with eps shrunk after each round as in Garanzha et al.
    The region's Newton systems share one pattern, analysed once (`NewtonSystem`, as
    the Newton finishers').
    """
    F = mesh.faces
    faces = np.flatnonzero(free[F].any(axis=1))
    Ff = F[faces]
    area3 = 0.5 * mesh.double_areas[faces]
    Pall = np.stack([uv[Ff[:, 1]] - uv[Ff[:, 0]], uv[Ff[:, 2]] - uv[Ff[:, 0]]], axis=-1)
    det_img = np.abs(Pall[:, 0, 0] * Pall[:, 1, 1] - Pall[:, 0, 1] * Pall[:, 1, 0])
    # the references are scaled to the region's mean area ratio, so det J ~ 1 there
    scale = float(det_img.sum() / (2.0 * area3.sum()))
    nv = mesh.n_vertices
    R = Rinv_all[faces] / np.sqrt(scale)
    weight = area3 / area3.sum()
    idx = np.flatnonzero(free)
    where = np.full(nv, -1)
    where[idx] = np.arange(idx.size)
    k = idx.size
    Mj, dof = jacobian_dofs(Ff, R, free, where)
    system = NewtonSystem(dof, 2 * k, backend)
    X = uv.copy()

    def evaluate(x: np.ndarray, eps: float, hessian: bool
                 ) -> tuple[float, np.ndarray, Any, float]:
        X[idx] = x.reshape(-1, 2)
        P = np.stack([X[Ff[:, 1]] - X[Ff[:, 0]], X[Ff[:, 2]] - X[Ff[:, 0]]], axis=-1)
        J = P @ R
        e, g, H = barrier_terms(J, theta, eps, hessian)
        D = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
        gx = np.einsum("fjc,fj->fc", Mj, g) * weight[:, None]
        grad = np.bincount(dof[system.ok], gx[system.ok], 2 * k)
        vals = None if H is None else system.values(chain_hessian(Mj, H) * weight[:, None, None])
        return float(np.dot(weight, e)), grad, vals, float(D.min())

    x = uv[idx].ravel().copy()
    E, g, H, dmin = evaluate(x, 1.0, False)
    eps = max(_EPS_START, 2.0 * abs(min(dmin, 0.0)))
    worst = [dmin]
    for r in range(max_rounds):
        if r >= _HOPELESS_AFTER and dmin < 0 and dmin < 0.5 * worst[r - _HOPELESS_AFTER]:
            break  # the worst face has not moved out of inversion: hopeless here
        worst.append(dmin)
        E, g, H, dmin = evaluate(x, eps, True)
        E_start = E
        x, E, dmin = _newton_at(evaluate, system, x, eps, (E, g, H, dmin))
        if dmin > 0 and eps < _EPS_DONE:
            break
        # Garanzha et al.'s schedule: follow the energy's settling, stay above the worst det
        sigma = max(1.0 - E / E_start, 0.1) if E_start > 0 else 0.1
        root = np.sqrt(eps * eps + dmin * dmin)
        chi_min = (0.5 * (dmin + root) if dmin >= 0 else 0.5 * eps * eps / (root - dmin))
        mu = (1.0 - sigma) * chi_min
        eps = 2.0 * np.sqrt(mu * (mu - dmin)) if dmin < mu else max(0.1 * eps, _EPS_FLOOR)
    X[idx] = x.reshape(-1, 2)
    return X.copy()


def _newton_at(evaluate: Any, system: NewtonSystem, x: np.ndarray, eps: float,
               state: tuple[float, np.ndarray, Any, float]) -> tuple[np.ndarray, float, float]:
    """Up to `_NEWTON_STEPS` backtracking Newton steps of the barrier at one `eps`.

    `evaluate(x, eps, hessian)` returns (energy, gradient, Hessian values on `system`'s
    pattern or None, worst det); `state` is its value at `x`. Returns the new x, its
    energy and its worst det.
    """
    E, g, H, dmin = state
    for _ in range(_NEWTON_STEPS):
        try:
            step = system.newton_step(H, g)
        except SolverError:
            break   # the shifted Hessian did not factor: no step at this eps
        t = 1.0
        slope = float(np.dot(g, step))
        while t > _MIN_STEP:
            E_new = evaluate(x + t * step, eps, False)[0]
            if E_new <= E + _ARMIJO * t * slope:
                break
            t *= 0.5
        if t <= _MIN_STEP:
            break
        x = x + t * step
        done = E - E_new <= _SETTLED * abs(E)
        E, g, H, dmin = evaluate(x, eps, True)
        if done:
            break
    return x, E, dmin


def near_folds(mesh: TriMesh, uv: np.ndarray, rings: int) -> np.ndarray:
    """(n,) bool: the vertices of the folded faces of `uv` and those within `rings` rings
    of them (grown one ring per pass, vectorised over the edges)."""
    F = mesh.faces
    region = np.zeros(mesh.n_vertices, dtype=bool)
    region[F[fold_faces(uv, F)].ravel()] = True
    return grow_rings(mesh, region, rings)


def untangle(mesh: TriMesh, z: np.ndarray, fixed: np.ndarray, *, theta: float = 0.0,
             rings: int = 2, rounds: int = 2, backend: str = "auto"
             ) -> tuple[np.ndarray, dict[str, Any]]:
    """Remove the folds of `z` by moving only vertices near them.

    Parameters
    ----------
    mesh : TriMesh
    z : (n,) complex array
        A map with folded faces.
    fixed : (n,) bool array
        Vertices that never move (the boundary).
    theta : float
        Weight of the area term against the conformal (MIPS) term, in [0, 1).
    rings, rounds : int
        The region starts `rings` rings around the folded faces' vertices and doubles
        each round while folds remain.
    backend : str
        Sparse backend for the Newton systems.

    Returns
    -------
    z : (n,) complex array
    info : dict
        ``moved_vertices``, ``rings``, ``rounds``, ``folds_after``.
    """
    F = mesh.faces
    uv = to_uv(z)
    Rinv_all = reference_inverse(mesh)
    info: dict[str, Any] = {}
    k = rings
    for r in range(rounds):
        if fold_faces(uv, F).size == 0:
            break
        free = near_folds(mesh, uv, k) & ~fixed
        uv = _untangle_region(mesh, uv, free, theta, Rinv_all, backend)
        info = {"moved_vertices": int(free.sum()), "rings": k, "rounds": r + 1}
        k *= 2
    info["folds_after"] = int(fold_faces(uv, F).size)
    return uv[:, 0] + 1j * uv[:, 1], info
