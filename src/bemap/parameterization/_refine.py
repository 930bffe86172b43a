r"""Refinements of the BEM maps beyond Algorithm 1 (private kernel of the default mode).

Three steps, each measured against the public peers (see ``docs/accuracy.md``):

`optimise_conformal_boundary`
    The conformal energy :math:`E_C = E_D - |f(M)|` minimised over the boundary
    angles by L-BFGS, the interior always the cotangent-harmonic extension (one
    factorization of :math:`L_D`, two solves per step). The BEM iteration (2.7)
    at beta = 0 converges slowly on the low frequencies of the boundary; this
    finishes the job. The boundary centroid is held at the origin by a penalty,
    the Moebius normalisation of (2.8).
`conformal_correction`
    Iteratively reweighted least-squares conformal maps with the boundary fixed:
    face f's conformal energy is weighted by :math:`1 / (|f(\tau)| \max(|\mu_f|, \epsilon))`
    so that the weighted energy approximates :math:`\sum_f |\mu_f|`, the
    unweighted mean Beltrami coefficient (the quantity Choi and Lui's map
    minimises). The area-weighted :math:`E_C` lets the distortion a ragged
    boundary forces spread into the interior; the L1 weighting confines it.
`untangle`
    Fold removal that keeps the map: only the vertices within a few rings of the
    folded faces move, by minimising an injectivity-barrier energy (the
    regularised MIPS / area energy of Garanzha et al., "Foldover-free maps in 50
    lines of code", 2021) with everything else fixed.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.optimize import minimize

from bemap.errors import SolverError
from bemap.mesh.core import TriMesh
from bemap.operators.geometry import (
    beltrami_coefficients,
    corner_angles,
    flipped_faces,
    vertex_area_ratios,
)
from bemap.parameterization._system import DiskSystem, to_uv
from bemap.solvers.sparse import SPDPattern

__all__ = ["conformal_correction", "map_measures", "near_folds", "optimise_conformal_boundary",
           "untangle"]


def map_measures(mesh: TriMesh, z: np.ndarray) -> dict[str, float]:
    """Angle-difference mean (4.1, degrees) and area-ratio SD (4.2) of a map."""
    uv = to_uv(z)
    d = np.abs(corner_angles(mesh.vertices, mesh.faces) - corner_angles(uv, mesh.faces))
    ratios = vertex_area_ratios(mesh.vertices, mesh.faces, uv)
    return {"angle_mean": float(np.degrees(d.mean())), "area_sd": float(ratios.std(ddof=1))}


def optimise_conformal_boundary(system: DiskSystem, z: np.ndarray, *, max_iter: int = 40,
                                centre_weight: float = 1.0) -> tuple[np.ndarray, int]:
    """Minimise :math:`E_D - |f(M)|` over the boundary angles; return the map and solves.

    Parameters
    ----------
    system : DiskSystem
    z : (n,) complex array
        Start map, boundary on the unit circle (the BEM conformal map).
    max_iter : int
        L-BFGS iterations.
    centre_weight : float
        Weight of the penalty ``|mean(z_B)|^2`` that fixes the Moebius freedom.

    Returns
    -------
    z : (n,) complex array
        Boundary on the unit circle, interior harmonic (cotangent weights).
    evaluations : int
        Energy and gradient evaluations (one interior solve of two columns each).
    """
    s = system
    w = s.w_d
    B = s.B
    nb = B.size
    base = z.copy()
    count = [0]
    # with the interior harmonic, (L z)_I = 0: the gradient (L z)_B and E_D = 1/2 Re(z_B^* (L z)_B)
    # need only the edges at the boundary
    at_b = np.flatnonzero(s.is_b[s.e0] | s.is_b[s.e1])
    pos = np.full(s.n, -1)
    pos[B] = np.arange(nb)
    ea, eb, wb = s.e0[at_b], s.e1[at_b], w[at_b]
    pa, pb = pos[ea], pos[eb]
    ka, kb = np.flatnonzero(pa >= 0), np.flatnonzero(pb >= 0)

    def fg(theta: np.ndarray) -> tuple[float, np.ndarray]:
        count[0] += 1
        zb = np.exp(1j * theta)
        full = base.copy()
        full[B] = zb
        full = s.solve_interior(w, full)
        wd = wb * (np.take(full, ea) - np.take(full, eb))
        g = (np.bincount(pa[ka], wd.real[ka], nb) - np.bincount(pb[kb], wd.real[kb], nb)
             + 1j * (np.bincount(pa[ka], wd.imag[ka], nb)
                     - np.bincount(pb[kb], wd.imag[kb], nb)))
        e_d = 0.5 * float(np.real(np.vdot(zb, g)))
        step = np.roll(theta, -1) - theta
        area = 0.5 * float(np.sum(np.sin(step)))
        grad = np.real(np.conj(g) * 1j * zb)
        grad -= 0.5 * (np.cos(np.roll(step, 1)) - np.cos(step))
        c = zb.mean()
        grad += centre_weight * 2.0 * np.real(np.conj(c) * 1j * zb) / nb
        return e_d - area + centre_weight * abs(c) ** 2, grad

    theta0 = np.unwrap(np.angle(z[B]))
    res = minimize(fg, theta0, jac=True, method="L-BFGS-B",
                   options={"maxiter": max_iter, "maxcor": 20, "gtol": 1e-12, "ftol": 1e-15})
    out = base.copy()
    out[B] = np.exp(1j * res.x)
    return s.solve_interior(w, out), count[0]


class _LSCMInterior:
    """Interior block of the face-weighted least-squares conformal energy, one pattern.

    The energy :math:`\\sum_f c_f (E_D^f - A^f)` of a map z is ``1/2 x^T H x`` with
    ``H = [[L, -C], [C, L]]`` over ``x = (u, v)``: L the cotangent Laplacian with
    face weights c, C the antisymmetric matrix of the weighted signed areas. The
    interior unknowns are interleaved (u_i, v_i) so the ordering sees 2x2 blocks.
    """

    def __init__(self, mesh: TriMesh, system: DiskSystem, backend: str) -> None:
        self.mesh = mesh
        self.sys = system
        n = mesh.n_vertices
        E = mesh.edges
        pos = np.full(n, -1, dtype=np.int64)
        pos[system.I] = np.arange(system.I.size)
        F = mesh.faces
        H = mesh.halfedges
        self.h_edge = mesh.halfedge_edges
        self.h_face = np.arange(3 * mesh.n_faces) // 3
        cot = 1.0 / np.tan(corner_angles(mesh.vertices, F))
        # halfedge 3f + c (F[f, c] -> F[f, c+1]) is opposite corner (c + 2) % 3
        self.h_cot = np.roll(cot, -2, axis=1).ravel()
        # +1 where the halfedge runs along its edge's (i < j) direction
        self.h_sign = np.where(H[:, 0] == E[mesh.halfedge_edges, 0], 1.0, -1.0)
        a, b = pos[E[:, 0]], pos[E[:, 1]]
        self.inner = np.flatnonzero((a >= 0) & (b >= 0))
        ia, ib = a[self.inner], b[self.inner]
        lo, hi = np.minimum(ia, ib), np.maximum(ia, ib)
        self.swap = ia > ib  # C is antisymmetric: its (lo, hi) entry changes sign
        k = system.I.size
        d = np.arange(k)
        rows = np.concatenate([2 * d, 2 * d, 2 * d + 1,
                               2 * lo, 2 * lo, 2 * lo + 1, 2 * lo + 1])
        cols = np.concatenate([2 * d, 2 * d + 1, 2 * d + 1,
                               2 * hi, 2 * hi + 1, 2 * hi, 2 * hi + 1])
        self.k = k
        self.pattern = SPDPattern(2 * k, rows, cols, backend=backend)
        cross = (a >= 0) != (b >= 0)
        self.cross = np.flatnonzero(cross)
        Ec = E[self.cross]
        first_inner = a[self.cross] >= 0
        self.cross_local = np.where(first_inner, a[self.cross], b[self.cross])
        self.cross_other = np.where(first_inner, Ec[:, 1], Ec[:, 0])
        # C's (inner, other) entry is +c_edge when the inner vertex is the edge's first
        self.cross_sign = np.where(first_inner, 1.0, -1.0)

    def solve(self, c: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Minimise the c-weighted conformal energy over the interior of `z` (boundary kept)."""
        m = self.mesh
        ce = c[self.h_face]
        ne = m.edges.shape[0]
        w = np.bincount(self.h_edge, 0.5 * ce * self.h_cot, ne)        # L's edge weights
        cc = np.bincount(self.h_edge, 0.5 * ce * self.h_sign, ne)      # C[i, j], i < j
        deg = np.bincount(m.edges[:, 0], w, m.n_vertices) + np.bincount(m.edges[:, 1], w,
                                                                          m.n_vertices)
        interior = self.sys.I
        dI = deg[interior]
        wi, ci = w[self.inner], np.where(self.swap, -cc[self.inner], cc[self.inner])
        k = self.k
        vals = np.concatenate([dI, np.zeros(k), dI, -wi, -ci, ci, -wi])
        self.pattern.factor(vals)
        # right-hand side: -(L + iC)_IB z_B, with L_ib = -w and C_ib = sign * cc
        zc = z[self.cross_other]
        coef = -w[self.cross] + 1j * self.cross_sign * cc[self.cross]
        rhs = -coef * zc
        re = np.bincount(self.cross_local, rhs.real, k)
        im = np.bincount(self.cross_local, rhs.imag, k)
        b = np.empty(2 * k)
        b[0::2], b[1::2] = re, im
        x = self.pattern.solve(b)
        out = z.copy()
        out[interior] = x[0::2] + 1j * x[1::2]
        return out


def conformal_correction(mesh: TriMesh, system: DiskSystem, z: np.ndarray, *,
                         iterations: int = 4, eps: float = 1e-3,
                         backend: str = "auto") -> tuple[np.ndarray, dict[str, Any]]:
    """L1-reweighted least-squares conformal correction of the interior, boundary fixed.

    Returns the iterate with the lowest mean angle difference (4.1) among the
    start and `iterations` reweighted solves that fold no more faces than the start.
    """
    V, F = mesh.vertices, mesh.faces
    ang3 = corner_angles(V, F)

    def angle_mean(zz: np.ndarray) -> float:
        return float(np.abs(ang3 - corner_angles(to_uv(zz), F)).mean())

    folds0 = flipped_faces(to_uv(z), F).size
    best, best_a = z, angle_mean(z)
    start_a = best_a
    system_l = _LSCMInterior(mesh, system, backend)
    cur = z
    taken = 0
    for it in range(iterations):
        uv = to_uv(cur)
        mu = np.abs(beltrami_coefficients(V, F, uv))
        a = uv[F[:, 1]] - uv[F[:, 0]]
        b = uv[F[:, 2]] - uv[F[:, 0]]
        a2 = np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
        a2 = np.maximum(a2, 1e-3 * float(np.median(a2)))
        c = 1.0 / (a2 * np.maximum(mu, eps))
        c /= c.mean()
        try:
            cur = system_l.solve(c, cur)
        except SolverError:  # reweighting made the system numerically singular: stop
            break
        if not np.isfinite(cur).all():
            break
        val = angle_mean(cur)
        if val < best_a and flipped_faces(to_uv(cur), F).size <= folds0:
            best, best_a, taken = cur, val, it + 1
    info = {"angle_mean_before": float(np.degrees(start_a)),
            "angle_mean_after": float(np.degrees(best_a)), "iterations": taken,
            "factorizations": system_l.pattern.factorizations}
    return best, info


# -- local untangling ------------------------------------------------------------------

def _reference_inverse(mesh: TriMesh) -> np.ndarray:
    """(m, 2, 2) inverse of each face's 3D triangle in its own plane, columns (p1-p0, p2-p0)."""
    V, F = mesh.vertices, mesh.faces
    e1 = V[F[:, 1]] - V[F[:, 0]]
    e2 = V[F[:, 2]] - V[F[:, 0]]
    l1 = np.linalg.norm(e1, axis=1)
    x = e1 / l1[:, None]
    x2 = np.einsum("ij,ij->i", e2, x)
    y2 = np.linalg.norm(e2 - x2[:, None] * x, axis=1)
    R = np.zeros((F.shape[0], 2, 2))
    R[:, 0, 0] = 1.0 / l1
    R[:, 0, 1] = -x2 / (l1 * y2)
    R[:, 1, 1] = 1.0 / y2
    return R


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
    # d vec(J) / d (x0, y0, x1, y1, x2, y2): (f, 4, 6)
    Mj = np.zeros((faces.size, 4, 6))
    for row, (rc, coord) in enumerate([(0, 0), (1, 0), (0, 1), (1, 1)]):
        r0, r1 = R[:, 0, rc], R[:, 1, rc]
        Mj[:, row, coord] = -(r0 + r1)
        Mj[:, row, 2 + coord] = r0
        Mj[:, row, 4 + coord] = r1
    # each face's 6 coordinates as free unknowns (2 * vertex + coordinate), -1 if fixed
    dof = np.where(free[Ff][:, :, None], 2 * where[Ff][:, :, None] + np.arange(2), -1)
    dof = dof.reshape(-1, 6)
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
    F, E = mesh.faces, mesh.edges
    region = np.zeros(mesh.n_vertices, dtype=bool)
    region[F[flipped_faces(uv, F)].ravel()] = True
    for _ in range(rings):
        hit = region[E[:, 0]] | region[E[:, 1]]
        region[E[hit].ravel()] = True
    return region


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
