r"""Cotangent, stretch and balanced Laplacians (paper eqs. 2.1-2.3).

All three share one sparsity pattern, the mesh edges plus the diagonal, so
bemap represents a Laplacian by its edge weights ``w`` of shape ``(e,)``:

.. math:: L = \sum_{e=(i,j)} w_e (e_i - e_j)(e_i - e_j)^T,

i.e. ``L[i, j] = -w_ij`` and ``L[i, i] = sum_j w_ij``. Energies, Frobenius norms
and sparse blocks are computed from ``w`` without forming L.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from bemap._typing import FloatArray, IndexArray
from bemap.mesh.core import TriMesh
from bemap.operators.geometry import corner_dots

__all__ = [
    "assemble_laplacian",
    "balanced_weights",
    "cotangent_laplacian",
    "cotangent_weights",
    "dirichlet_energy",
    "laplacian_frobenius_norm",
    "stretch_weights",
]


def _corner_edge(mesh: TriMesh) -> IndexArray:
    """(m, 3) index of the edge opposite each corner."""
    # halfedge 3f+c goes F[f,c] -> F[f,c+1]; it is opposite corner c+2.
    he = mesh.halfedge_edges.reshape(-1, 3)
    return np.roll(he, -1, axis=1)


def _scatter(mesh: TriMesh, corner_values: FloatArray) -> FloatArray:
    return np.asarray(np.bincount(_corner_edge(mesh).ravel(), weights=corner_values.ravel(),
                                  minlength=len(mesh.edges)), dtype=np.float64)


def cotangent_weights(mesh: TriMesh) -> FloatArray:
    r"""(e,) edge weights :math:`w_{ij} = \tfrac12(\cot\theta_{ij} + \cot\theta_{ji})` of (2.1).

    Trusts a mesh without degenerate faces (see `require_manifold`).

    Examples
    --------
    >>> m = TriMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    >>> cotangent_weights(m).round(6).tolist()   # edges (0,1), (0,2), (1,2)
    [0.5, 0.5, 0.0]
    """
    dots = corner_dots(mesh.vertices, mesh.faces)
    cot = dots / mesh.double_areas[:, None]
    return 0.5 * _scatter(mesh, cot)


def stretch_weights(mesh: TriMesh, uv: FloatArray) -> FloatArray:
    r"""(e,) edge weights of the stretch Laplacian :math:`L_S(f)` of (2.2).

    Each corner contributes :math:`\cot\theta(f)/\sigma_{f^{-1}}/2 =
    \langle a_f, b_f\rangle / (4|\tau|)`, the exact polynomial form of
    :math:`\cot\theta(f)\,|f(\tau)|/|\tau|` (valid for folded image triangles too),
    so that :math:`\tfrac12 f^* L_S f = \sum_\tau |f(\tau)|^2/|\tau|`.

    Parameters
    ----------
    mesh : TriMesh
    uv : (n, 2) float array
        The map f.
    """
    dots = corner_dots(uv, mesh.faces)
    return _scatter(mesh, dots / (2.0 * mesh.double_areas)[:, None])


def laplacian_frobenius_norm(mesh: TriMesh, w: FloatArray) -> float:
    """Frobenius norm of the Laplacian with edge weights `w`, diagonal included."""
    E = mesh.edges
    d = np.bincount(E[:, 0], w, mesh.n_vertices) + np.bincount(E[:, 1], w, mesh.n_vertices)
    return float(np.sqrt(2.0 * np.dot(w, w) + np.dot(d, d)))


def balanced_weights(w_d: FloatArray, norm_d: float, w_s: FloatArray, norm_s: float,
                     beta: float) -> FloatArray:
    r"""(e,) weights of the balanced Laplacian (2.3).

    .. math:: L_\beta = (1-\beta) L_D/\|L_D\|_F + \beta L_S/\|L_S\|_F
    """
    return (1.0 - beta) / norm_d * w_d + beta / norm_s * w_s


def dirichlet_energy(mesh: TriMesh, w: FloatArray, uv: FloatArray) -> float:
    r""":math:`\tfrac12 f^* L f = \tfrac12\sum_e w_e |f_i - f_j|^2` for edge weights `w`.

    Examples
    --------
    >>> m = TriMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    >>> round(dirichlet_energy(m, cotangent_weights(m), m.vertices[:, :2]), 12)  # = area
    0.5
    """
    E = mesh.edges
    D = uv[E[:, 0]] - uv[E[:, 1]]
    return 0.5 * float(np.dot(w, np.einsum("ed,ed->e", D, D)))


def assemble_laplacian(mesh: TriMesh, w: FloatArray) -> sp.csr_array:
    """(n, n) sparse Laplacian with edge weights `w` (positive semi-definite convention)."""
    E = mesh.edges
    n = mesh.n_vertices
    d = np.bincount(E[:, 0], w, n) + np.bincount(E[:, 1], w, n)
    rows = np.concatenate([E[:, 0], E[:, 1], np.arange(n)])
    cols = np.concatenate([E[:, 1], E[:, 0], np.arange(n)])
    vals = np.concatenate([-w, -w, d])
    return sp.csr_array(sp.coo_array((vals, (rows, cols)), shape=(n, n)))


def cotangent_laplacian(mesh: TriMesh) -> sp.csr_array:
    """(n, n) cotangent Laplacian L_D of (2.1).

    Examples
    --------
    >>> m = TriMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    >>> bool(np.allclose(cotangent_laplacian(m).sum(axis=1), 0.0))
    True
    """
    return assemble_laplacian(mesh, cotangent_weights(mesh))

