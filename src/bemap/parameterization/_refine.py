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

from bemap.mesh.core import TriMesh
from bemap.operators.geometry import beltrami_coefficients, corner_angles, flipped_faces
from bemap.parameterization._system import DiskSystem, to_uv
from bemap.solvers.sparse import SPDPattern

__all__ = ["conformal_correction", "optimise_conformal_boundary", "untangle"]


def _polygon_area(zb: np.ndarray) -> float:
    return 0.5 * float(np.sum((np.conj(zb) * np.roll(zb, -1)).imag))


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

    def fg(theta: np.ndarray) -> tuple[float, np.ndarray]:
        count[0] += 1
        zb = np.exp(1j * theta)
        full = base.copy()
        full[B] = zb
        full = s.solve_interior(w, full)
        d = np.take(full, s.e0) - np.take(full, s.e1)
        wd = w * d
        # the gradient of E_D is L z; on the interior it vanishes (harmonic)
        g = (np.bincount(s.e0, wd.real, s.n) - np.bincount(s.e1, wd.real, s.n)
             + 1j * (np.bincount(s.e0, wd.imag, s.n) - np.bincount(s.e1, wd.imag, s.n)))[B]
        e_d = 0.5 * float(np.einsum("e,e->", w, d.real * d.real + d.imag * d.imag))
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
        self.pos = pos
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
        I = self.sys.I
        dI = deg[I]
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
        out[I] = x[0::2] + 1j * x[1::2]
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
        cur = system_l.solve(c, cur)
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


def _barrier_energy(P: np.ndarray, Rinv: np.ndarray, area: np.ndarray, theta: float,
                    eps: float) -> tuple[float, np.ndarray]:
    """Regularised MIPS + area energy of faces with image edge matrices P (f, 2, 2)."""
    J = P @ Rinv
    a, b, c, d = J[:, 0, 0], J[:, 0, 1], J[:, 1, 0], J[:, 1, 1]
    D = a * d - b * c
    root = np.sqrt(eps * eps + D * D)
    chi = 0.5 * (D + root)
    dchi = 0.5 * (1.0 + D / root)
    tr = a * a + b * b + c * c + d * d
    e = (1.0 - theta) * tr / chi + theta * (D * D + 1.0) / chi
    cof = np.stack([np.stack([d, -c], axis=-1), np.stack([-b, a], axis=-1)], axis=-2)
    dD = (-(1.0 - theta) * tr * dchi / chi ** 2
          + theta * (2.0 * D / chi - (D * D + 1.0) * dchi / chi ** 2))
    dJ = ((1.0 - theta) * 2.0 / chi)[:, None, None] * J + dD[:, None, None] * cof
    dP = dJ @ np.transpose(Rinv, (0, 2, 1))
    return float(np.dot(area, e)), area[:, None, None] * dP


def _untangle_region(mesh: TriMesh, uv: np.ndarray, free: np.ndarray, theta: float,
                     Rinv_all: np.ndarray) -> np.ndarray:
    """Move the `free` vertices of `uv` to remove folds; everything else is fixed."""
    F = mesh.faces
    faces = np.flatnonzero(free[F].any(axis=1))
    Ff = F[faces]
    area3 = 0.5 * mesh.double_areas[faces]
    Pall = np.stack([uv[Ff[:, 1]] - uv[Ff[:, 0]], uv[Ff[:, 2]] - uv[Ff[:, 0]]], axis=-1)
    det_img = Pall[:, 0, 0] * Pall[:, 1, 1] - Pall[:, 0, 1] * Pall[:, 1, 0]
    scale = np.sqrt(max(float(np.abs(det_img).sum()) / (2.0 * float(area3.sum())), 1e-300))
    Rinv = Rinv_all[faces] / scale
    weight = area3 / area3.sum()
    idx = np.flatnonzero(free)
    where = np.full(mesh.n_vertices, -1)
    where[idx] = np.arange(idx.size)
    X = uv.copy()

    def unpack(x: np.ndarray) -> np.ndarray:
        X[idx] = x.reshape(-1, 2)
        return X

    def fg(x: np.ndarray, eps: float) -> tuple[float, np.ndarray]:
        Y = unpack(x)
        P = np.stack([Y[Ff[:, 1]] - Y[Ff[:, 0]], Y[Ff[:, 2]] - Y[Ff[:, 0]]], axis=-1)
        E, dP = _barrier_energy(P, Rinv, weight, theta, eps)
        g1, g2 = dP[:, :, 0], dP[:, :, 1]
        grad = np.zeros((mesh.n_vertices, 2))
        np.add.at(grad, Ff[:, 1], g1)
        np.add.at(grad, Ff[:, 2], g2)
        np.add.at(grad, Ff[:, 0], -(g1 + g2))
        return E, grad[idx].ravel()

    x = uv[idx].ravel().copy()

    def min_det(x: np.ndarray) -> float:
        Y = unpack(x)
        P = np.stack([Y[Ff[:, 1]] - Y[Ff[:, 0]], Y[Ff[:, 2]] - Y[Ff[:, 0]]], axis=-1)
        J = P @ Rinv
        return float((J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]).min())

    dmin = min_det(x)
    eps = max(1e-3, 2.0 * abs(min(dmin, 0.0)))
    for _ in range(40):
        res = minimize(fg, x, args=(eps,), jac=True, method="L-BFGS-B",
                       options={"maxiter": 300, "maxcor": 10})
        x = res.x
        dmin = min_det(x)
        if dmin > 0 and eps <= 1e-6:
            break
        eps = max(eps * (0.1 if dmin > 0 else 0.5), 1e-9)
    return unpack(x).copy()


def untangle(mesh: TriMesh, z: np.ndarray, fixed: np.ndarray, *, theta: float = 0.0,
             rings: int = 2, rounds: int = 4) -> tuple[np.ndarray, dict[str, Any]]:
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
    F, E = mesh.faces, mesh.edges
    uv = to_uv(z)
    Rinv_all = _reference_inverse(mesh)
    info: dict[str, Any] = {}
    k = rings
    for r in range(rounds):
        bad = flipped_faces(uv, F)
        if bad.size == 0:
            break
        region = np.zeros(mesh.n_vertices, dtype=bool)
        region[F[bad].ravel()] = True
        for _ in range(k):
            hit = region[E[:, 0]] | region[E[:, 1]]
            region[E[hit].ravel()] = True
        free = region & ~fixed
        uv = _untangle_region(mesh, uv, free, theta, Rinv_all)
        info = {"moved_vertices": int(free.sum()), "rings": k, "rounds": r + 1}
        k *= 2
    info["folds_after"] = int(flipped_faces(uv, F).size)
    return uv[:, 0] + 1j * uv[:, 1], info
