"""The interior/boundary block systems shared by every disk map (private kernel).

Inputs are validated by the public entry points (`require_disk`); this module
trusts them.
"""

from __future__ import annotations

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.mesh.core import TriMesh
from bemap.operators.laplacian import cotangent_weights, laplacian_frobenius_norm
from bemap.solvers.sparse import SPDPattern


class _Block:
    """One principal block L[S, S] of an edge-weighted Laplacian, plus L[S, T] products."""

    def __init__(self, mesh: TriMesh, S: IndexArray, pos: IndexArray, in_s: np.ndarray,
                 backend: str) -> None:
        E = mesh.edges
        k = S.size
        self.S = S
        inner = in_s[E[:, 0]] & in_s[E[:, 1]]
        cross = in_s[E[:, 0]] != in_s[E[:, 1]]
        self.inner = np.flatnonzero(inner)
        a, b = pos[E[inner, 0]], pos[E[inner, 1]]
        rows = np.concatenate([np.arange(k), np.minimum(a, b)])
        cols = np.concatenate([np.arange(k), np.maximum(a, b)])
        self.pattern = SPDPattern(k, rows, cols, backend=backend)
        # coupling edges: local index in S, global index of the other end
        self.cross = np.flatnonzero(cross)
        Ec = E[cross]
        s_first = in_s[Ec[:, 0]]
        self.cross_local = pos[np.where(s_first, Ec[:, 0], Ec[:, 1])]
        self.cross_other = np.where(s_first, Ec[:, 1], Ec[:, 0])
        self.k = k

    def factor(self, w: FloatArray, degree: FloatArray) -> None:
        self.pattern.factor(np.concatenate([degree[self.S], -w[self.inner]]))

    def solve_from(self, w: FloatArray, values: FloatArray) -> FloatArray:
        """Solve ``L[S,S] x = -L[S,T] values[T]`` where `values` is (n, 2) global."""
        wc = w[self.cross]
        rhs = np.empty((self.k, 2))
        for d in range(2):
            rhs[:, d] = np.bincount(self.cross_local, wc * values[self.cross_other, d],
                                    minlength=self.k)
        return self.pattern.solve(rhs)


class DiskSystem:
    """Interior and boundary blocks of the disk Laplacians, built once per mesh.

    Parameters
    ----------
    mesh : TriMesh
        A validated disk.
    boundary : (b,) int array
        Its boundary loop.
    backend : str
        Sparse backend (see `bemap.solvers`).
    """

    def __init__(self, mesh: TriMesh, boundary: IndexArray, *, backend: str = "auto") -> None:
        self.mesh = mesh
        n = mesh.n_vertices
        self.B = np.asarray(boundary, dtype=np.int64)
        is_b = np.zeros(n, dtype=bool)
        is_b[self.B] = True
        self.is_b = is_b
        self.I = np.flatnonzero(~is_b)
        pos = np.empty(n, dtype=np.int64)
        pos[self.I] = np.arange(self.I.size)
        pos[self.B] = np.arange(self.B.size)
        self.interior = _Block(mesh, self.I, pos, ~is_b, backend)
        self.boundary = _Block(mesh, self.B, pos, is_b, backend)
        self.edges = mesh.edges
        P = mesh.vertices[mesh.faces]
        self.double_area = np.linalg.norm(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]), axis=1)
        self.corner_edge = np.roll(mesh.halfedge_edges.reshape(-1, 3), -1, axis=1).ravel()
        self.w_d = cotangent_weights(mesh)
        self.norm_d = laplacian_frobenius_norm(mesh, self.w_d)
        self.backend = self.interior.pattern.backend

    @property
    def factorizations(self) -> int:
        return self.interior.pattern.factorizations + self.boundary.pattern.factorizations

    def degree(self, w: FloatArray) -> FloatArray:
        E = self.edges
        n = self.mesh.n_vertices
        return np.bincount(E[:, 0], w, n) + np.bincount(E[:, 1], w, n)

    def stretch_weights(self, uv: FloatArray) -> FloatArray:
        F = self.mesh.faces
        P = uv[F]
        a = np.roll(P, -1, axis=1) - P
        b = np.roll(P, -2, axis=1) - P
        dots = np.einsum("fcd,fcd->fc", a, b) / (2.0 * self.double_area)[:, None]
        return np.bincount(self.corner_edge, dots.ravel(), minlength=len(self.edges))

    def norm(self, w: FloatArray) -> float:
        d = self.degree(w)
        return float(np.sqrt(2.0 * np.dot(w, w) + np.dot(d, d)))

    def edge_energy(self, w: FloatArray, uv: FloatArray) -> float:
        D = uv[self.edges[:, 0]] - uv[self.edges[:, 1]]
        return 0.5 * float(np.dot(w, np.einsum("ed,ed->e", D, D)))

    def solve_interior(self, w: FloatArray, uv: FloatArray, *, factor: bool = True) -> FloatArray:
        """Return a copy of `uv` with the interior replaced by the harmonic extension."""
        if factor:
            self.interior.factor(w, self.degree(w))
        out = uv.copy()
        out[self.I] = self.interior.solve_from(w, uv)
        return out

    def solve_boundary(self, w: FloatArray, values: FloatArray, *,
                       factor: bool = True) -> FloatArray:
        """(b, 2) solution of ``L_BB x = -L_BI values_I``."""
        if factor:
            self.boundary.factor(w, self.degree(w))
        return self.boundary.solve_from(w, values)
