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
    corner_angles,
    count_folds,
    face_frames,
    flipped_faces,
    signed_areas,
    vertex_area_ratios,
)
from bemap.parameterization._engine import solve_interior_safe
from bemap.parameterization._system import DiskSystem, to_uv
from bemap.solvers.sparse import SPDPattern

__all__ = ["fold_free", "grow_rings", "minimise_mips", "monotone_boundary", "near_folds",
           "tutte_clamp", "untangle"]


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
        z_local, local = untangle(mesh, z, system.is_b, theta=theta)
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






def _reference_inverse(mesh: TriMesh, faces: IndexArray | None = None) -> np.ndarray:
    """(m, 2, 2) inverse of each face's 3D triangle in its own plane, columns (p1-p0, p2-p0)
    (of the faces `faces` only, when given), from its `face_frames` layout."""
    p1, p2, _ = face_frames(mesh.vertices, mesh.faces if faces is None else mesh.faces[faces])
    l1, x2, y2 = p1.real, p2.real, p2.imag
    R = np.zeros((l1.size, 2, 2))
    R[:, 0, 0] = 1.0 / l1
    R[:, 0, 1] = -x2 / (l1 * y2)
    R[:, 1, 1] = 1.0 / y2
    return R


def _jacobian_dofs(F: IndexArray, R: np.ndarray, free: np.ndarray, where: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """d vec(J) / d (x0, y0, x1, y1, x2, y2) per face, (f, 4, 6), for J = P R with P the
    image edge matrix; and each face's 6 coordinates as unknowns, (f, 6): ``2 * where[v] +
    coordinate`` for a free vertex v, -1 for a fixed one."""
    Mj = np.zeros((F.shape[0], 4, 6))
    for row, (rc, coord) in enumerate([(0, 0), (1, 0), (0, 1), (1, 1)]):
        r0, r1 = R[:, 0, rc], R[:, 1, rc]
        Mj[:, row, coord] = -(r0 + r1)
        Mj[:, row, 2 + coord] = r0
        Mj[:, row, 4 + coord] = r1
    dof = np.where(free[F][:, :, None], 2 * where[F][:, :, None] + np.arange(2), -1)
    return Mj, dof.reshape(-1, 6)


def grow_rings(mesh: TriMesh, region: np.ndarray, rings: int) -> np.ndarray:
    """(n,) bool: `region` and the vertices within `rings` rings of it (one ring per pass,
    vectorised over the edges; `region` is grown in place)."""
    E = mesh.edges
    for _ in range(rings):
        hit = region[E[:, 0]] | region[E[:, 1]]
        region[E[hit].ravel()] = True
    return region


def _barrier_terms(J: np.ndarray, theta: float, eps: float, hessian: bool
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Per-face energy, gradient (f, 4) and PSD-projected Hessian (f, 4, 4) in vec(J).

    The regularised energy of Garanzha et al. (2021):
    ``((1 - theta) tr(J^T J) + theta (det^2 + 1)) / chi(det, eps)`` with
    ``chi = (det + sqrt(eps^2 + det^2)) / 2``, which is a barrier against
    inversion as eps -> 0 (MIPS, the conformal distortion, for theta = 0).
    """
    j = J.reshape(-1, 4)
    a, b, c, d = j[:, 0], j[:, 1], j[:, 2], j[:, 3]
    D = a * d - b * c
    root = np.sqrt(eps * eps + D * D)
    # chi = (D + root) / 2, written without the cancellation that makes it 0 for D << -eps
    chi = np.where(D >= 0, 0.5 * (D + root), 0.5 * eps * eps / (root - np.minimum(D, 0.0)))
    dchi = chi / root
    gD = np.stack([d, -c, -b, a], axis=1)
    N = (1.0 - theta) * (a * a + b * b + c * c + d * d) + theta * (D * D + 1.0)
    gN = (1.0 - theta) * 2.0 * j + (theta * 2.0 * D)[:, None] * gD
    gchi = dchi[:, None] * gD
    e = N / chi
    g = gN / chi[:, None] - (N / chi ** 2)[:, None] * gchi
    if not hessian:
        return e, g, None
    HD = np.zeros((4, 4))
    HD[0, 3] = HD[3, 0] = 1.0
    HD[1, 2] = HD[2, 1] = -1.0
    d2chi = chi * (root - D) / root ** 3
    outer = gD[:, :, None] * gD[:, None, :]
    HN = ((1.0 - theta) * 2.0 * np.eye(4) + (theta * 2.0) * outer
          + (theta * 2.0 * D)[:, None, None] * HD)
    Hchi = d2chi[:, None, None] * outer + dchi[:, None, None] * HD
    cross = gN[:, :, None] * gchi[:, None, :]
    sym = cross + np.transpose(cross, (0, 2, 1))
    H = (HN / chi[:, None, None] - sym / (chi ** 2)[:, None, None]
         - (N / chi ** 2)[:, None, None] * Hchi
         + (2.0 * N / chi ** 3)[:, None, None] * (gchi[:, :, None] * gchi[:, None, :]))
    lam, Q = np.linalg.eigh(H)
    H = (Q * np.maximum(lam, 0.0)[:, None, :]) @ np.transpose(Q, (0, 2, 1))
    return e, g, H


def _barrier_energy(P: np.ndarray, Rinv: np.ndarray, area: np.ndarray, theta: float,
                    eps: float) -> tuple[float, np.ndarray]:
    """Total barrier energy of faces with image edge matrices P (f, 2, 2), and dE/dP."""
    e, g, _ = _barrier_terms(P @ Rinv, theta, eps, hessian=False)
    dJ = g.reshape(-1, 2, 2)
    return float(np.dot(area, e)), area[:, None, None] * (dJ @ np.transpose(Rinv, (0, 2, 1)))


def _untangle_region(mesh: TriMesh, uv: np.ndarray, free: np.ndarray, theta: float,
                     Rinv_all: np.ndarray, max_rounds: int = 40) -> np.ndarray:
    """Move the `free` vertices of `uv` to remove folds; everything else is fixed.

    Projected Newton on the barrier energy (sparse Hessian, per-face PSD projection,
    backtracking line search), with eps shrunk after each round as in Garanzha et al.
    """
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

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
    Mj, dof = _jacobian_dofs(Ff, R, free, where)
    X = uv.copy()

    def evaluate(x: np.ndarray, eps: float, hessian: bool
                 ) -> tuple[float, np.ndarray, Any, float]:
        X[idx] = x.reshape(-1, 2)
        P = np.stack([X[Ff[:, 1]] - X[Ff[:, 0]], X[Ff[:, 2]] - X[Ff[:, 0]]], axis=-1)
        J = P @ R
        e, g, H = _barrier_terms(J, theta, eps, hessian)
        D = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
        gx = np.einsum("fjc,fj->fc", Mj, g) * weight[:, None]
        ok = dof >= 0
        grad = np.bincount(dof[ok], gx[ok], 2 * k)
        hess = None
        if H is not None:
            Hx = np.einsum("fja,fjk,fkb->fab", Mj, H, Mj) * weight[:, None, None]
            both = ok[:, :, None] & ok[:, None, :]
            rows = np.broadcast_to(dof[:, :, None], Hx.shape)[both]
            cols = np.broadcast_to(dof[:, None, :], Hx.shape)[both]
            hess = sp.csc_matrix((Hx[both], (rows, cols)), shape=(2 * k, 2 * k))
        return float(np.dot(weight, e)), grad, hess, float(D.min())

    x = uv[idx].ravel().copy()
    E, g, H, dmin = evaluate(x, 1.0, False)
    eps = max(1e-3, 2.0 * abs(min(dmin, 0.0)))
    worst = [dmin]
    for r in range(max_rounds):
        if r >= 20 and dmin < 0 and dmin < 0.5 * worst[r - 20]:
            break  # the worst face has not moved out of inversion: hopeless here
        worst.append(dmin)
        E, g, H, dmin = evaluate(x, eps, True)
        E_start = E
        for _ in range(8):  # Newton steps at this eps
            reg = 1e-9 * max(float(np.abs(H.diagonal()).max()), 1e-300)
            step = spla.spsolve((H + reg * sp.identity(2 * k, format="csc")).tocsc(), -g)
            t = 1.0
            slope = float(np.dot(g, step))
            while t > 1e-6:
                E_new = evaluate(x + t * step, eps, False)[0]
                if E_new <= E + 1e-4 * t * slope:
                    break
                t *= 0.5
            if t <= 1e-6:
                break
            x = x + t * step
            done = E - E_new <= 1e-9 * abs(E)
            E, g, H, dmin = evaluate(x, eps, True)
            if done:
                break
        if dmin > 0 and eps < 1e-4:
            break
        # Garanzha et al.'s schedule: follow the energy's settling, stay above the worst det
        sigma = max(1.0 - E / E_start, 0.1) if E_start > 0 else 0.1
        root = np.sqrt(eps * eps + dmin * dmin)
        chi_min = (0.5 * (dmin + root) if dmin >= 0 else 0.5 * eps * eps / (root - dmin))
        mu = (1.0 - sigma) * chi_min
        eps = 2.0 * np.sqrt(mu * (mu - dmin)) if dmin < mu else max(0.1 * eps, 1e-12)
    X[idx] = x.reshape(-1, 2)
    return X.copy()


def near_folds(mesh: TriMesh, uv: np.ndarray, rings: int) -> np.ndarray:
    """(n,) bool: the vertices of the folded faces of `uv` and those within `rings` rings
    of them (grown one ring per pass, vectorised over the edges)."""
    F = mesh.faces
    region = np.zeros(mesh.n_vertices, dtype=bool)
    region[F[flipped_faces(uv, F)].ravel()] = True
    return grow_rings(mesh, region, rings)


def untangle(mesh: TriMesh, z: np.ndarray, fixed: np.ndarray, *, theta: float = 0.0,
             rings: int = 2, rounds: int = 2) -> tuple[np.ndarray, dict[str, Any]]:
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

    Returns
    -------
    z : (n,) complex array
    info : dict
        ``moved_vertices``, ``rings``, ``rounds``, ``folds_after``.
    """
    F = mesh.faces
    uv = to_uv(z)
    Rinv_all = _reference_inverse(mesh)
    info: dict[str, Any] = {}
    k = rings
    for r in range(rounds):
        if flipped_faces(uv, F).size == 0:
            break
        free = near_folds(mesh, uv, k) & ~fixed
        uv = _untangle_region(mesh, uv, free, theta, Rinv_all)
        info = {"moved_vertices": int(free.sum()), "rings": k, "rounds": r + 1}
        k *= 2
    info["folds_after"] = int(flipped_faces(uv, F).size)
    return uv[:, 0] + 1j * uv[:, 1], info


def minimise_mips(mesh: TriMesh, z: np.ndarray, fixed: np.ndarray, *, max_iter: int = 60,
                  rtol: float = 1e-4, backend: str = "auto", measure: str = "angle",
                  patience: int | None = None) -> tuple[np.ndarray, dict[str, Any]]:
    r"""Lower the angle (or area) distortion of a fold-free map, keeping it fold-free.

    Projected Newton on the MIPS energy :math:`\frac1m \sum_f \mathrm{tr}(J_f^T J_f) /
    \det J_f` (each face's conformal distortion, the same weight for every face as in
    the angle-difference mean (4.1)) over the faces that touch a free vertex, with the
    per-face PSD-projected Hessian on one symbolic analysis and a line search that
    takes no step through a zero-area face (backtracking, or doubling the full step
    while the energy falls). The energy is scale-free, so
    a limb that a conformal map shrinks below what double precision resolves keeps
    representable triangles: the distortion goes into area, which it does not see.

    With ``measure="area"`` the energy is instead the area distortion
    :math:`\sum_f |\tau_f| (\det J_f + 1 / \det J_f) / |M|`, ``J_f`` scaled so that
    ``det J_f = 1`` where the face keeps its share of the area (Garanzha et al.'s
    barrier at theta = 1), and the iterate kept is the one with the lowest area-ratio
    SD (4.2).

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
    R = _reference_inverse(mesh, faces)
    idx = np.flatnonzero(~fixed)
    where = np.full(mesh.n_vertices, -1)
    where[idx] = np.arange(idx.size)
    k2 = 2 * idx.size
    Mj, dof = _jacobian_dofs(F, R, ~fixed, where)
    ok = dof >= 0
    both = ok[:, :, None] & ok[:, None, :]
    rows = np.broadcast_to(dof[:, :, None], both.shape)[both]
    cols = np.broadcast_to(dof[:, None, :], both.shape)[both]
    upper = rows <= cols
    # the Hessian's upper triangle on one pattern: each face's entries summed into slots
    key = rows[upper] * k2 + cols[upper]
    diag = np.arange(k2) * (k2 + 1)
    slots, slot_of = np.unique(np.concatenate([key, diag]), return_inverse=True)
    slot_of_entry = slot_of[:key.size]
    on_diag = np.zeros(slots.size)
    on_diag[slot_of[key.size:]] = 1.0
    pattern = SPDPattern(k2, slots // k2, slots % k2, backend=backend)
    m = mesh.n_faces
    X = to_uv(z).copy()
    theta = 0.0 if measure == "angle" else 1.0
    if measure == "angle":
        weight: float | np.ndarray = 1.0 / m
    else:
        a3 = mesh.double_areas
        weight = (a3 / a3.sum())[faces]
        # det J = 1 where a face keeps its share of the image area (the boundary is fixed)
        scale = np.sqrt(a3.sum() / np.abs(signed_areas(X, mesh.faces)).sum() / 2.0)
        R = R * scale
        Mj *= scale
    A3 = mesh.corner_angles[faces]
    rest = 0.0   # the fixed faces' share of the angle mean
    if measure == "angle":
        rest = float(np.abs(np.delete(mesh.corner_angles, faces, axis=0)
                            - corner_angles(X, np.delete(mesh.faces, faces, axis=0))).sum())

    def evaluate(x: np.ndarray, hessian: bool) -> tuple[float, np.ndarray, np.ndarray | None]:
        X[idx] = x.reshape(-1, 2)
        P = np.stack([X[F[:, 1]] - X[F[:, 0]], X[F[:, 2]] - X[F[:, 0]]], axis=-1)
        J = P @ R
        if not (J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0] > 0.0).all():
            return np.inf, np.zeros(0), None
        e, g, H = _barrier_terms(J, theta, 0.0, hessian)   # eps = 0: no regularisation
        gx = np.einsum("fjc,fj->fc", Mj, g * np.reshape(weight, (-1, 1)))
        grad = np.bincount(dof[ok], gx[ok], k2)
        vals = None
        if H is not None:
            Hx = np.einsum("fja,fjk,fkb->fab", Mj, H * np.reshape(weight, (-1, 1, 1)), Mj,
                           optimize=True)
            vals = np.bincount(slot_of_entry, Hx[both][upper], slots.size)
        return float(np.sum(e * weight)), grad, vals

    def score(x: np.ndarray) -> float:
        X[idx] = x.reshape(-1, 2)
        if measure == "area":
            return float(vertex_area_ratios(mesh.vertices, mesh.faces, X).std(ddof=1))
        return float(np.degrees((rest + np.abs(A3 - corner_angles(X, F)).sum()) / (3 * m)))

    x = X[idx].ravel().copy()
    E, g, vals = evaluate(x, True)
    E0 = E
    best_x, best_a = x.copy(), score(x)
    a0, best_it = best_a, 0
    stop, it = "max_iter", 0
    for it in range(1, max_iter + 1):
        assert vals is not None
        vals = vals + 1e-9 * float(vals[on_diag > 0].max()) * on_diag   # positive definite
        try:
            pattern.factor(vals)
            step = -pattern.solve(g)
        except SolverError:
            stop, it = "stationary", it - 1
            break
        slope = float(np.dot(g, step))
        t = 1.0
        while t > 1e-8:
            E_new = evaluate(x + t * step, False)[0]
            if E_new <= E + 1e-4 * t * slope:
                break
            t *= 0.5
        if not slope < 0.0 or t <= 1e-8:
            stop, it = "stationary", it - 1
            break
        if t == 1.0:
            # a crushed face's term 1/det falls all along the step and Newton's full step
            # only grows it by half: steps twice as long are taken while they lower E
            while t < 1024.0:
                E_try = evaluate(x + 2.0 * t * step, False)[0]
                if not E_try < E_new:
                    break
                t, E_new = 2.0 * t, E_try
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
    X[idx] = best_x.reshape(-1, 2)
    return X[:, 0] + 1j * X[:, 1], {
        "iterations": it, "stop": stop, "energy_before": E0, "energy_after": E,
        f"{name}_before": a0, f"{name}_after": best_a, "best_iteration": best_it,
        "moved_vertices": int(idx.size)}
