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

__all__ = ["barrier_terms", "jacobian_dofs", "reference_inverse"]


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
