"""Step 2 of the fusion: the head bent towards the face's landmarks, the iteration (5.4)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from bemap._typing import FloatArray, IndexArray
from bemap.applications.fuse.align import _check_indices
from bemap.errors import LandmarkError, SolverError
from bemap.mesh.core import TriMesh
from bemap.operators.laplacian import cotangent_laplacian
from bemap.solvers.sparse import factor_spd

__all__ = ["DEFAULT_LAMBDA2", "Deformation", "LandmarkDeformer", "deform_to_landmarks"]


#: the paper's lambda^2 of (5.4)
DEFAULT_LAMBDA2 = 0.03


@dataclass(frozen=True)
class Deformation:
    """The head after (5.4).

    Attributes
    ----------
    vertices : (n, 3) float array
    residuals : list of float
        Largest landmark distance to its target after each iteration (head units),
        the initial one first.
    iterations : int
    """

    vertices: FloatArray
    residuals: list[float]
    iterations: int


def deform_to_landmarks(mesh: TriMesh, landmarks: IndexArray, targets: FloatArray, *,
                        lam2: float = DEFAULT_LAMBDA2, iterations: int = 30,
                        tol: float = 1e-5, backend: str = "auto") -> Deformation:
    r"""Bend `mesh` so its landmark vertices approach `targets`: the iteration (5.4).

    Each step solves :math:`(L_D^\top L_D + \lambda^2 P^\top P) \Delta = \lambda^2
    P^\top (q - V^{(k)}_P)` with the one factorization of the original mesh's
    cotangent Laplacian; the displacement stays biharmonic-smooth and the landmark
    residual shrinks geometrically (faster for larger lambda).

    Parameters
    ----------
    mesh, landmarks, lam2, backend
        As for `LandmarkDeformer`.
    targets : (k, 3) float array
        The landmarks' targets q.
    iterations, tol
        As for `LandmarkDeformer.deform`.

    Returns
    -------
    Deformation

    Raises
    ------
    LandmarkError
        Bad indices, repeated landmarks, non-finite targets.
    ValueError
        lam2 not positive.

    Examples
    --------
    >>> from bemap.shapes import bumpy_cap
    >>> m = bumpy_cap(8, rng=0)
    >>> d = deform_to_landmarks(m, np.array([0]), m.vertices[[0]] + [0, 0, 0.1], lam2=1.0)
    >>> bool(d.residuals[-1] < 1e-3 * d.residuals[0])
    True
    """
    return LandmarkDeformer(mesh, landmarks, lam2=lam2, backend=backend).deform(
        targets, iterations=iterations, tol=tol)


class LandmarkDeformer:
    """The iteration (5.4) for one mesh and landmark set: factored once, run for many targets.

    Parameters
    ----------
    mesh : TriMesh
        A manifold, connected surface.
    landmarks : (k,) int array
        Vertex indices P.
    lam2 : float, optional
        lambda^2.
    fixed : (j,) int array, optional
        Vertices that do not move (a Dirichlet condition); default none.
    backend : str, optional
        Sparse backend.

    Raises
    ------
    LandmarkError
        Bad or repeated indices.
    ValueError
        lam2 not positive.
    SolverError
        A singular system (a head of several components).
    """

    def __init__(self, mesh: TriMesh, landmarks: IndexArray, *, lam2: float = DEFAULT_LAMBDA2,
                 fixed: IndexArray | None = None, backend: str = "auto") -> None:
        if not lam2 > 0:
            raise ValueError(f"lam2 must be positive, got {lam2}")
        self.mesh = mesh
        self.P = _check_indices(landmarks, mesh.vertices, "landmarks", min_count=1)
        self.lam2 = float(lam2)
        n, P = mesh.n_vertices, self.P
        free = np.ones(n, dtype=bool)
        if fixed is not None:
            free[np.asarray(fixed, dtype=np.int64)] = False
            if not free[P].all():
                raise LandmarkError("a landmark is also a fixed vertex; the deformation cannot "
                                    "move it")
        self.free = np.flatnonzero(free)
        pos = np.full(n, -1, dtype=np.int64)
        pos[self.free] = np.arange(self.free.size)
        self.Pf = pos[P]
        L = cotangent_laplacian(mesh)
        A = sp.csr_array(L.T @ L + sp.coo_array((np.full(P.size, lam2), (P, P)), shape=(n, n)))
        try:
            self.pattern = factor_spd(A[self.free][:, self.free], backend=backend)
        except SolverError as exc:
            raise SolverError(f"the deformation system of (5.4) is singular ({exc}); is the "
                              "mesh connected?") from None
        V = mesh.vertices
        self.diag = float(np.linalg.norm(V.max(0) - V.min(0)))

    def deform(self, targets: FloatArray, *, iterations: int = 30, tol: float = 1e-5
               ) -> Deformation:
        """Run (5.4) from the mesh's own vertices towards `targets`.

        Parameters
        ----------
        targets : (k, 3) float array
            The landmarks' targets q.
        iterations : int, optional
            At most this many steps.
        tol : float, optional
            Stop once every landmark is within `tol` times the bounding-box diagonal.

        Returns
        -------
        Deformation

        Raises
        ------
        LandmarkError
            Targets of another shape, or not finite.
        """
        P = self.P
        q = np.asarray(targets, dtype=np.float64)
        if q.shape != (P.size, 3) or not np.isfinite(q).all():
            raise LandmarkError(f"expected ({P.size}, 3) finite landmark targets, got shape "
                                f"{q.shape}")
        m = self.free.size
        V = self.mesh.vertices.copy()
        residuals = [float(np.linalg.norm(V[P] - q, axis=1).max())]
        k = 0
        for k in range(1, iterations + 1):  # noqa: B007 - optimiser iterations
            r = q - V[P]
            for c in range(3):
                rhs = np.zeros(m)
                np.add.at(rhs, self.Pf, self.lam2 * r[:, c])
                V[self.free, c] += self.pattern.solve(rhs)
            residuals.append(float(np.linalg.norm(V[P] - q, axis=1).max()))
            if residuals[-1] <= tol * self.diag:
                break
        return Deformation(V, residuals, k)
