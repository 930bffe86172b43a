r"""The injectivity barrier shared by fold repair and the Newton finishers.

Per face, the regularised energy of Garanzha et al. ("Foldover-free maps in 50 lines of
code", 2021) in the Jacobian ``J = P R`` of the face's map, with ``P`` its image edge
matrix and ``R`` the inverse of its 3D triangle in its own plane; its gradient and its
PSD-projected Hessian in vec(J), and the chain rule to the vertex coordinates.
"""

from __future__ import annotations

import numpy as np

from bemap._typing import IndexArray
from bemap.mesh.core import TriMesh
from bemap.operators.geometry import face_frames
from bemap.solvers.sparse import SPDPattern

__all__ = ["NewtonSystem", "barrier_terms", "chain_hessian", "jacobian_dofs",
           "reference_inverse"]

#: the Newton systems' shift, a fraction of their largest diagonal entry
SHIFT = 1e-9


def reference_inverse(mesh: TriMesh, faces: IndexArray | None = None) -> np.ndarray:
    """(m, 2, 2) inverse of each face's 3D triangle in its own plane, columns (p1-p0, p2-p0)
    (of the faces `faces` only, when given), from its `face_frames` layout."""
    p1, p2, _ = face_frames(mesh.vertices, mesh.faces if faces is None else mesh.faces[faces])
    l1, x2, y2 = p1.real, p2.real, p2.imag
    R = np.zeros((l1.size, 2, 2))
    R[:, 0, 0] = 1.0 / l1
    R[:, 0, 1] = -x2 / (l1 * y2)
    R[:, 1, 1] = 1.0 / y2
    return R


def jacobian_dofs(F: IndexArray, R: np.ndarray, free: np.ndarray, where: np.ndarray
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


def barrier_terms(J: np.ndarray, theta: float, eps: float, hessian: bool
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
    d2chi = chi * (root - D) / root ** 3
    # the energy is psi(I, D) with I = |J|^2: its derivatives in those two invariants
    psi_i = (1.0 - theta) / chi
    psi_d = 2.0 * theta * D / chi - N * dchi / chi ** 2
    psi_id = -(1.0 - theta) * dchi / chi ** 2
    psi_dd = (2.0 * theta / chi - 4.0 * theta * D * dchi / chi ** 2 - N * d2chi / chi ** 2
              + 2.0 * N * dchi ** 2 / chi ** 3)
    H = _projected_hessian(j, D, psi_i, psi_d, psi_id, psi_dd)
    return e, g, H


def _projected_hessian(j: np.ndarray, D: np.ndarray, psi_i: np.ndarray, psi_d: np.ndarray,
                       psi_id: np.ndarray, psi_dd: np.ndarray) -> np.ndarray:
    """(f, 4, 4) PSD projection of the Hessian in vec(J) of an energy psi(|J|^2, det J).

    The analytic eigensystem of a 2D isotropic energy (Smith, de Goes and Kim, "Analytic
    eigensystems for isotropic distortion energies", 2019): with the rotation-variant
    SVD ``J = U diag(s1, s2) V^T``, the twist ``U [[0, -1], [1, 0]] V^T / sqrt 2`` and
    the flip ``U [[0, 1], [1, 0]] V^T / sqrt 2`` are eigenvectors with eigenvalues
    ``2 psi_I + psi_D`` and ``2 psi_I - psi_D``; the scalings ``U e_k e_k^T V^T`` span a
    2 x 2 block. Each eigenvalue is clamped at 0 in closed form (no `eigh`, about 20x
    faster on small regions); `tests/parameterization/test_barrier.py` checks it
    against the eigen-projection of the finite-difference Hessian.
    """
    a, b, c, d = j[:, 0], j[:, 1], j[:, 2], j[:, 3]
    E, F, G, Hh = 0.5 * (a + d), 0.5 * (a - d), 0.5 * (c + b), 0.5 * (c - b)
    q, r = np.hypot(E, Hh), np.hypot(F, G)
    s1, s2 = q + r, q - r
    a1, a2 = np.arctan2(G, F), np.arctan2(Hh, E)
    phi, nu = 0.5 * (a2 + a1), -0.5 * (a2 - a1)   # U = rot(phi), V = rot(nu)
    u = np.stack([np.cos(phi), np.sin(phi)], axis=1), np.stack([-np.sin(phi), np.cos(phi)],
                                                              axis=1)
    v = np.stack([np.cos(nu), np.sin(nu)], axis=1), np.stack([-np.sin(nu), np.cos(nu)],
                                                            axis=1)

    def vec(x: np.ndarray, y: np.ndarray) -> np.ndarray:   # vec(x y^T), row-major
        return (x[:, :, None] * y[:, None, :]).reshape(-1, 4)

    basis = np.stack([vec(u[0], v[0]), vec(u[1], v[1]),
                      (vec(u[1], v[0]) - vec(u[0], v[1])) / np.sqrt(2.0),
                      (vec(u[1], v[0]) + vec(u[0], v[1])) / np.sqrt(2.0)], axis=2)
    # the scaling block: psi_ID (a b^T + b a^T) + psi_DD b b^T + 2 psi_I + psi_D swap,
    # with a = 2 (s1, s2), b = (s2, s1)
    A11 = 4.0 * psi_id * D + psi_dd * s2 * s2 + 2.0 * psi_i
    A22 = 4.0 * psi_id * D + psi_dd * s1 * s1 + 2.0 * psi_i
    A12 = 2.0 * psi_id * (s1 * s1 + s2 * s2) + psi_dd * D + psi_d
    mean, half = 0.5 * (A11 + A22), 0.5 * (A11 - A22)
    rad = np.hypot(half, A12)
    omega = 0.5 * np.arctan2(A12, half)
    cw, sw = np.cos(omega), np.sin(omega)
    hi, lo = np.maximum(mean + rad, 0.0), np.maximum(mean - rad, 0.0)
    S = np.zeros((j.shape[0], 4, 4))
    S[:, 0, 0] = hi * cw * cw + lo * sw * sw
    S[:, 1, 1] = hi * sw * sw + lo * cw * cw
    S[:, 0, 1] = S[:, 1, 0] = (hi - lo) * cw * sw
    S[:, 2, 2] = np.maximum(2.0 * psi_i + psi_d, 0.0)
    S[:, 3, 3] = np.maximum(2.0 * psi_i - psi_d, 0.0)
    return basis @ S @ np.transpose(basis, (0, 2, 1))


def chain_hessian(Mj: np.ndarray, H: np.ndarray) -> np.ndarray:
    """(f, 6, 6) ``Mj^T H Mj`` per face: the Hessian (f, 4, 4) in vec(J) taken to the
    face's six vertex coordinates (`jacobian_dofs`); batched matrix products, about 30x
    faster than the equivalent three-operand einsum."""
    return np.transpose(Mj, (0, 2, 1)) @ (H @ Mj)


class NewtonSystem:
    """The Newton systems' upper triangle on one sparse pattern, analysed once: each
    face's (6, 6) block in its vertices' coordinates summed into the pattern's slots."""

    def __init__(self, dof: np.ndarray, k2: int, backend: str) -> None:
        self.ok = dof >= 0
        self.both = self.ok[:, :, None] & self.ok[:, None, :]
        rows = np.broadcast_to(dof[:, :, None], self.both.shape)[self.both]
        cols = np.broadcast_to(dof[:, None, :], self.both.shape)[self.both]
        self.upper = rows <= cols
        key = rows[self.upper] * k2 + cols[self.upper]
        diag = np.arange(k2) * (k2 + 1)
        slots, slot_of = np.unique(np.concatenate([key, diag]), return_inverse=True)
        self.n_slots = slots.size
        self.slot_of_entry = slot_of[:key.size]
        self.on_diag = np.zeros(slots.size)
        self.on_diag[slot_of[key.size:]] = 1.0
        self.pattern = SPDPattern(k2, slots // k2, slots % k2, backend=backend)

    def values(self, Hx: np.ndarray) -> np.ndarray:
        """The pattern's values from the per-face blocks `Hx` (f, 6, 6)."""
        return np.bincount(self.slot_of_entry, Hx[self.both][self.upper], self.n_slots)

    def newton_step(self, vals: np.ndarray, g: np.ndarray) -> np.ndarray:
        """``-H^-1 g`` with H shifted to positive definite (`SolverError` if it fails)."""
        vals = vals + SHIFT * float(vals[self.on_diag > 0].max()) * self.on_diag
        self.pattern.factor(vals)
        return -self.pattern.solve(g)
