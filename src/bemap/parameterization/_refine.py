r"""Refinements of the BEM maps beyond Algorithm 1 (private kernel of the default mode).

Three steps, each measured against the public peers (see ``docs/accuracy.md``):

`optimise_conformal_boundary`
    The conformal energy :math:`E_C = E_D - |f(M)|` minimised over the boundary
    angles by L-BFGS, the interior always the cotangent-harmonic extension (one
    factorization of :math:`L_D`, two solves per step). The BEM iteration (2.7)
    at beta = 0 converges slowly on the low frequencies of the boundary; this
    finishes the job. The boundary centroid is held at the origin by a penalty,
    the Moebius normalisation of (2.8).
`boundary_first_disk`
    A disk conformal map built from log scale factors instead of positions,
    after Sawhney and Crane's boundary first flattening (BFF, 2017): the
    boundary's scale factors u are iterated until the flattened boundary turns
    like a circle, then the boundary is placed on the unit circle by its new
    arc length and the interior is harmonic. On a shape whose limbs map to
    exponentially small arcs, u is merely large and negative there, while the
    energy minimised by the two other steps scales with the square of the image
    size and no longer sees those limbs (it stalls, and folds them).
`conformal_correction`
    Iteratively reweighted least-squares conformal maps with the boundary fixed:
    face f's conformal energy is weighted by :math:`1 / (|f(\tau)| \max(|\mu_f|, \epsilon))`
    so that the weighted energy approximates :math:`\sum_f |\mu_f|`, the
    unweighted mean Beltrami coefficient (the quantity Choi and Lui's map
    minimises). The area-weighted :math:`E_C` lets the distortion a ragged
    boundary forces spread into the interior; the L1 weighting confines it.

Fold repair is in `bemap.parameterization._folds`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bemap.errors import SolverError
from bemap.mesh.core import TriMesh
from bemap.operators.geometry import (
    beltrami_coefficients,
    corner_angles,
    face_frames,
    fold_faces,
    signed_areas,
)
from bemap.parameterization._system import DiskSystem, to_uv
from bemap.solvers.sparse import SPDPattern

__all__ = ["boundary_first_disk", "conformal_correction", "optimise_conformal_boundary"]


def optimise_conformal_boundary(system: DiskSystem, z: np.ndarray, *, max_iter: int = 40,
                                centre_weight: float = 1.0
                                ) -> tuple[np.ndarray, int, dict[str, Any]]:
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
    stop : dict
        ``stop`` ("converged": L-BFGS met its tolerance, "max_iter", or "stationary": its
        line search found no lower energy), ``iterations`` and scipy's ``message``.
    """
    from scipy.optimize import minimize  # only here: SciPy's optimize loads slowly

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
    # scipy's status: 0 its tolerance met, 1 the iteration limit, 2 the line search found
    # no step that lowers E_C measurably (at the precision of the energy)
    stop = {"stop": {0: "converged", 1: "max_iter"}.get(int(res.status), "stationary"),
            "iterations": int(res.nit), "message": str(res.message)}
    return s.solve_interior(w, out), count[0], stop


def boundary_first_disk(mesh: TriMesh, system: DiskSystem, *, iterations: int = 10,
                        floor: float | None = None) -> tuple[np.ndarray, dict[str, Any]]:
    r"""A disk conformal map from boundary scale factors (boundary first flattening).

    With :math:`L` the cotangent Laplacian, :math:`\Omega_i = 2\pi - \sum \theta` the
    interior angle defects and :math:`k_i = \pi - \sum \theta` the boundary turning
    angles, log scale factors u make the surface flat inside and turn its boundary
    by :math:`\tilde k = k + (L u)_B` when :math:`(L u)_I = -\Omega_I` (a discrete
    Yamabe equation). Each iteration sets the circle's turning for the current
    boundary lengths :math:`\tilde\ell_{ij} = e^{(u_i + u_j) / 2} \ell_{ij}`,
    :math:`\tilde k_i = \pi (\tilde\ell_{i-1} + \tilde\ell_i) / \sum \tilde\ell`,
    and solves that Neumann problem for u (consistent by Gauss-Bonnet; one
    vertex pinned, one factorization of L for all iterations). The boundary is
    then put on the unit circle at its new arc length, and the interior is the
    cotangent-harmonic extension. The iteration settles in a few steps, then
    drifts slowly along the disk's Moebius automorphisms, which change the map
    little; `iterations` (10) stops it there.

    Parameters
    ----------
    mesh : TriMesh
    system : DiskSystem
        The mesh's disk system.
    iterations : int
        Scale-factor iterations.
    floor : float, optional
        Hold every boundary u at or above ``-floor``: no part of the boundary shrinks
        by more than ``exp(-floor)``. A limb that a conformal map shrinks below what
        double precision resolves (its map folds whatever is done) is then mapped
        larger, and less conformally, instead.

    Returns
    -------
    z : (n,) complex array
        Boundary on the unit circle, interior harmonic.
    info : dict
        ``iterations``, ``log_scale_range`` (the boundary's max - min u: how many
        e-folds the map shrinks its most crowded boundary part by) and
        ``last_change`` (the largest change of a boundary u in the last iteration).
    """
    s = system
    n = mesh.n_vertices
    B = s.B
    asum = np.bincount(mesh.faces.ravel(), mesh.corner_angles.ravel(), n)
    rhs0 = asum - 2.0 * np.pi   # -Omega inside
    k = np.pi - asum[B]
    V = mesh.vertices
    ell = np.linalg.norm(np.take(V, np.roll(B, -1), axis=0) - np.take(V, B, axis=0), axis=1)
    pinned = int(s.I[0]) if s.I.size else n - 1
    keep = np.ones(n, dtype=bool)
    keep[pinned] = False
    blk = s.interior
    blk.factor_subset(s.w_d, s.degree(s.w_d), keep)
    ub = np.zeros(B.size)
    change = np.inf

    def lengths(ub: np.ndarray) -> np.ndarray:
        g = 0.5 * (ub + np.roll(ub, -1))
        return np.exp(g - g.max()) * ell

    for _ in range(iterations):
        lt = lengths(ub)
        rhs = rhs0.copy()
        rhs[B] = np.pi * (lt + np.roll(lt, 1)) / lt.sum() - k
        u = blk.pattern.solve(np.where(keep, rhs, 0.0)[:, None])[:, 0]
        new = np.take(u, B)
        new = new - new.max()
        if floor is not None:
            new = np.maximum(new, -floor)
        change = float(np.abs(new - ub).max())
        ub = new
    lt = lengths(ub)
    theta = 2.0 * np.pi * np.concatenate([[0.0], np.cumsum(lt[:-1])]) / lt.sum()
    z = np.zeros(n, dtype=np.complex128)
    z[B] = np.exp(1j * theta)
    z = s.solve_interior(s.w_d, z)
    return z, {"iterations": iterations, "log_scale_range": float(-ub.min()),
               "last_change": change}


class _LSCMInterior:
    """Interior block of the face-weighted least-squares conformal energy, one pattern.

    The energy :math:`\\sum_f c_f (E_D^f - A^f)` of a map z is ``1/2 x^T H x`` with
    ``H = [[L, -C], [C, L]]`` over ``x = (u, v)``: L the cotangent Laplacian with
    face weights c, C the antisymmetric matrix of the weighted signed areas. That
    real 2k x 2k system is the complex Hermitian k x k system ``(L + iC) z = b``
    (``z^H (L + iC) z = x^T H x``), which is solved instead: the Laplacian's own
    pattern, about a third of the factorization work and one symbolic analysis of
    k unknowns instead of 2k.
    """

    def __init__(self, mesh: TriMesh, system: DiskSystem, backend: str) -> None:
        self.mesh = mesh
        self.sys = system
        n = mesh.n_vertices
        E = mesh.edges
        pos = np.full(n, -1, dtype=np.int64)
        pos[system.I] = np.arange(system.I.size)
        H = mesh.halfedges
        self.h_edge = mesh.halfedge_edges
        self.h_face = np.arange(3 * mesh.n_faces) // 3
        cot = 1.0 / np.tan(mesh.corner_angles)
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
        self.k = k
        self.pattern = SPDPattern(k, np.concatenate([d, lo]), np.concatenate([d, hi]),
                                  backend=backend, hermitian=True)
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
        self.pattern.factor(np.concatenate([dI + 0j, -wi + 1j * ci]))
        # right-hand side: -(L + iC)_IB z_B, with L_ib = -w and C_ib = sign * cc
        zc = z[self.cross_other]
        coef = -w[self.cross] + 1j * self.cross_sign * cc[self.cross]
        rhs = -coef * zc
        b = (np.bincount(self.cross_local, rhs.real, k)
             + 1j * np.bincount(self.cross_local, rhs.imag, k))
        x = self.pattern.solve(b)
        out = z.copy()
        out[interior] = x
        return out


def conformal_correction(mesh: TriMesh, system: DiskSystem, z: np.ndarray, *,
                         iterations: int = 4, eps: float = 1e-3,
                         backend: str = "auto") -> tuple[np.ndarray, dict[str, Any]]:
    """L1-reweighted least-squares conformal correction of the interior, boundary fixed.

    Returns the iterate with the lowest mean angle difference (4.1) among the
    start and `iterations` reweighted solves that fold no more faces than the start.
    """
    V, F = mesh.vertices, mesh.faces
    ang3 = mesh.corner_angles

    def angle_mean(zz: np.ndarray) -> float:
        return float(np.abs(ang3 - corner_angles(to_uv(zz), F)).mean())

    folds0 = fold_faces(to_uv(z), F).size
    best, best_a = z, angle_mean(z)
    start_a = best_a
    system_l = _LSCMInterior(mesh, system, backend)
    cur = z
    taken = 0
    frames = face_frames(V, F)
    for it in range(iterations):
        uv = to_uv(cur)
        mu = np.abs(beltrami_coefficients(V, F, uv, frames=frames))
        a2 = np.abs(2.0 * signed_areas(uv, F))   # twice the image areas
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
        if val < best_a and fold_faces(to_uv(cur), F).size <= folds0:
            best, best_a, taken = cur, val, it + 1
    info = {"angle_mean_before": float(np.degrees(start_a)),
            "angle_mean_after": float(np.degrees(best_a)), "iterations": taken,
            "factorizations": system_l.pattern.factorizations}
    return best, info
