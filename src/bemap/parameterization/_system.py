"""The interior/boundary block systems shared by every disk map (private kernel).

Maps are complex vectors ``z = u + i v`` here, as in the paper. Index arrays are
stored contiguous and gathers use `np.take` (several times faster than fancy
indexing of ``(n, 2)`` rows); the hot loop makes no BLAS calls, so MKL's
PARDISO threads and OpenBLAS's threads never compete for the two cores.
Inputs are validated by the public entry points (`require_disk`); this module
trusts them.
"""

from __future__ import annotations

import functools

import numpy as np
import scipy.sparse as sp

from bemap._typing import IndexArray
from bemap.mesh.core import TriMesh
from bemap.solvers.sparse import SPDPattern

ComplexArray = np.ndarray


def _c(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.int64)


class _Block:
    """One principal block L[S, S] of an edge-weighted Laplacian, plus its coupling L[S, T].

    With ``embedded=True`` the block lives in one n x n pattern over every vertex and
    edge, with the rows outside S set to the identity and their couplings to zero;
    any other vertex set (the pinned system of (2.4)) can then be factored on the
    same symbolic analysis (`factor_subset`). Otherwise the pattern is L[S, S] alone.
    """

    def __init__(self, mesh: TriMesh, S: IndexArray, pos: IndexArray, in_s: np.ndarray,
                 backend: str, *, embedded: bool = False) -> None:
        E = mesh.edges
        k = S.size
        self.S = _c(S)
        inner = in_s[E[:, 0]] & in_s[E[:, 1]]
        cross = in_s[E[:, 0]] != in_s[E[:, 1]]
        self.embedded = embedded
        self.inner = _c(np.flatnonzero(inner))
        self.cross = _c(np.flatnonzero(cross))
        Ec = E[cross]
        s_first = in_s[Ec[:, 0]]
        local = np.where(s_first, Ec[:, 0], Ec[:, 1])
        self.cross_other = _c(np.where(s_first, Ec[:, 1], Ec[:, 0]))
        if embedded:
            n = mesh.n_vertices
            a, b = E[:, 0], E[:, 1]
            size = n
            self.in_s = in_s
            self.T = _c(np.flatnonzero(~in_s))
            self.inner_mask = inner
            self.ends = (_c(a), _c(b))
            self.cross_local = _c(local)
        else:
            a, b = pos[E[inner, 0]], pos[E[inner, 1]]
            size = k
            self.cross_local = _c(pos[local])
        rows = np.concatenate([np.arange(size), np.minimum(a, b)])
        cols = np.concatenate([np.arange(size), np.maximum(a, b)])
        self.pattern = SPDPattern(size, rows, cols, backend=backend)
        self.size = size
        self._factored: np.ndarray | None = None

    def values(self, w: np.ndarray, degree: np.ndarray) -> np.ndarray:
        """The pattern's upper-triangle values for the weights `w`."""
        if self.embedded:
            return np.concatenate([np.where(self.in_s, degree, 1.0),
                                   np.where(self.inner_mask, -w, 0.0)])
        return np.concatenate([np.take(degree, self.S), -np.take(w, self.inner)])

    def factor(self, w: np.ndarray, degree: np.ndarray) -> None:
        if w is self._factored:  # same weights object: the factorization is current
            return
        self.pattern.factor(self.values(w, degree))
        self._factored = w

    @property
    def has_factor(self) -> bool:
        return self._factored is not None

    def factor_subset(self, w: np.ndarray, degree: np.ndarray, keep: np.ndarray) -> None:
        """Factor L[keep, keep] (rows outside `keep` identity) on the embedded pattern."""
        inner = np.take(keep, self.ends[0]) & np.take(keep, self.ends[1])
        self.pattern.factor(np.concatenate([np.where(keep, degree, 1.0),
                                            np.where(inner, -w, 0.0)]))
        self._factored = None

    def rhs(self, w: np.ndarray, z: ComplexArray, *, invert: bool = False) -> np.ndarray:
        """(size, 2) real and imaginary parts of the right-hand side of `solve_from`."""
        zt = np.take(z, self.cross_other)
        b = np.take(w, self.cross) / np.conj(zt) if invert else np.take(w, self.cross) * zt
        re = np.bincount(self.cross_local, b.real, minlength=self.size).astype(np.float64,
                                                                                copy=False)
        im = np.bincount(self.cross_local, b.imag, minlength=self.size).astype(np.float64,
                                                                                copy=False)
        if self.embedded:
            zT = np.take(z, self.T)
            re[self.T] = zT.real
            im[self.T] = zT.imag
        return np.column_stack([re, im])

    def solve_from(self, w: np.ndarray, z: ComplexArray, *, invert: bool = False
                   ) -> ComplexArray:
        """Solve ``L[S,S] x = -L[S,T] z[T]`` for complex `z` (n,) with the current factor.

        With ``invert=True`` the right-hand side uses ``1 / conj(z)`` (inversion in
        the unit circle, (2.7)), computed only where it is needed: on T's vertices
        next to S. Embedded blocks return all n values, with ``x[T] = z[T]`` exactly
        (the identity rows of T carry z's values through the solve).
        """
        # one back-substitution with both parts as columns: the factor is read once
        X = self.pattern.solve(self.rhs(w, z, invert=invert))
        return X[:, 0] + 1j * X[:, 1]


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
        self.n = n
        self.B = _c(boundary)
        is_b = np.zeros(n, dtype=bool)
        is_b[self.B] = True
        self.is_b = is_b
        self.I = _c(np.flatnonzero(~is_b))
        pos = np.empty(n, dtype=np.int64)
        pos[self.I] = np.arange(self.I.size)
        pos[self.B] = np.arange(self.B.size)
        self.interior = _Block(mesh, self.I, pos, ~is_b, backend, embedded=True)
        self.boundary = _Block(mesh, self.B, pos, is_b, backend)
        self.e0 = _c(mesh.edges[:, 0])
        self.e1 = _c(mesh.edges[:, 1])
        self.n_edges = len(mesh.edges)
        self._stretch = self._stretch_matrix(mesh)
        k = self.n_edges
        self._incidence = sp.csr_array(sp.coo_array(
            (np.ones(2 * k), (np.concatenate([self.e0, self.e1]), np.tile(np.arange(k), 2))),
            shape=(n, k)))
        self._degree_of: np.ndarray | None = None
        self._degree: np.ndarray = np.zeros(0)
        # the cotangent weights (2.1) are the same corner sums over the surface's own
        # triangles: K times the squared 3D edge lengths (cot = dot / (2 area))
        d3 = mesh.vertices[mesh.edges[:, 0]] - mesh.vertices[mesh.edges[:, 1]]
        self.w_d = np.asarray(self._stretch @ np.einsum("ij,ij->i", d3, d3))
        self.norm_d = self.norm(self.w_d)
        self.w_d_normed = self.w_d / self.norm_d  # L_0: one array, so it is factored once
        self.backend = self.interior.pattern.backend

    @property
    def factorizations(self) -> int:
        return self.interior.pattern.factorizations + self.boundary.pattern.factorizations

    def degree(self, w: np.ndarray) -> np.ndarray:
        """(n,) row sums of the Laplacian with weights `w`, kept for the last `w` object
        (both blocks of one iteration factor the same weights)."""
        if w is not self._degree_of:
            self._degree = np.asarray(self._incidence @ w)  # 3x faster than two bincounts
            self._degree_of = w
        return self._degree

    def stretch_weights(self, z: ComplexArray, sq: np.ndarray | None = None) -> np.ndarray:
        """(e,) weights of L_S(f) (2.2): a corner adds its image edge-vector dot / (4 |tau|).

        By the law of cosines the dot at a corner is half the sum of the squared
        image lengths of its two edges minus that of the opposite one, so the
        weights are one fixed sparse (e, e) matrix, built once per mesh, times the
        squared image edge lengths `sq` (`edge_sq`, computed here when not given).
        """
        if sq is None:
            sq = self.edge_sq(z)
        return np.asarray(self._stretch @ sq)

    def _stretch_matrix(self, mesh: TriMesh) -> sp.csr_array:
        """(e, e) matrix K with L_S(f)'s weights = K @ edge_sq(f), built without a sort.

        Halfedge ``h = 3f + j`` of edge e is opposite corner ``(j + 2) % 3`` of face
        f, which adds ``(sq[a] + sq[b] - sq[e]) / (8 |tau_f|)`` to weight e, a and b
        being the edges of f's other two halfedges. Taking the halfedges in edge
        order gives the rows already sorted; the (at most two) diagonal entries of
        a row are left as duplicates, which the product sums.

        K is symmetric: edges a and e of one face add that face's 1 / (8 |tau|) to both
        K[a, e] and K[e, a], and two edges share at most one face. So the gradient of
        E_S = sq^T K sq / 2 in `sq` is ``K sq``, L_S(f)'s weights themselves.
        """
        order = mesh.halfedge_order
        he = mesh.halfedge_edges.reshape(-1, 3)
        h = np.take(0.25 / mesh.double_areas, order // 3)  # 1 / (8 |tau_f|)
        N = order.size
        cols = np.empty(3 * N, dtype=np.int32)
        cols[0::3] = np.take(np.roll(he, -1, axis=1).ravel(), order)  # the next halfedge's
        cols[1::3] = np.take(np.roll(he, -2, axis=1).ravel(), order)  # the one after
        cols[2::3] = np.take(he.ravel(), order)
        vals = np.empty(3 * N)
        vals[0::3] = h
        vals[1::3] = h
        vals[2::3] = -h
        counts = mesh.edge_face_counts
        indptr = np.concatenate([[0], 3 * np.cumsum(counts)])
        k = self.n_edges
        return sp.csr_array((vals, cols, indptr.astype(np.int32)), shape=(k, k))

    def norm(self, w: np.ndarray) -> float:
        d = self.degree(w)
        return float(np.sqrt(2.0 * np.einsum("e,e->", w, w) + np.einsum("i,i->", d, d)))

    def edge_sq(self, z: ComplexArray) -> np.ndarray:
        """(e,) squared edge lengths |z_i - z_j|^2 in the image."""
        d = np.take(z, self.e0) - np.take(z, self.e1)
        return d.real * d.real + d.imag * d.imag

    def solve_interior(self, w: np.ndarray, z: ComplexArray, *, factor: bool = True
                       ) -> ComplexArray:
        """Return a copy of `z` with the interior replaced by the harmonic extension."""
        if factor:
            self.interior.factor(w, self.degree(w))
        return self.interior.solve_from(w, z)

    def precondition(self, g: ComplexArray, w: np.ndarray) -> ComplexArray:
        """(n,) ``L_II^-1 g_I`` (zero on the boundary) with the interior factor at hand,
        or that of the weights `w` when there is none."""
        blk = self.interior
        if not blk.has_factor:
            blk.factor(w, self.degree(w))
        b = np.zeros((self.n, 2))
        b[self.I, 0] = np.take(g.real, self.I)
        b[self.I, 1] = np.take(g.imag, self.I)
        X = blk.pattern.solve(b)
        return X[:, 0] + 1j * X[:, 1]

    @functools.cached_property
    def difference(self) -> tuple[sp.csr_array, sp.csr_array]:
        """(e, n) D with ``D z = z[e0] - z[e1]``, and its transpose, both CSR."""
        k = self.n_edges
        D = sp.csr_array(sp.coo_array(
            (np.concatenate([np.ones(k), -np.ones(k)]),
             (np.tile(np.arange(k), 2), np.concatenate([self.e0, self.e1]))),
            shape=(k, self.n)))
        return D, sp.csr_array(D.T)

    def apply(self, w: np.ndarray, z: ComplexArray) -> ComplexArray:
        """(n,) ``L z`` for the Laplacian with edge weights `w` (``D^T diag(w) D z``)."""
        D, DT = self.difference
        re = DT @ (w * (D @ np.ascontiguousarray(z.real)))
        im = DT @ (w * (D @ np.ascontiguousarray(z.imag)))
        return re + 1j * im

    def energy_gradient_weights(self, beta: float, z: ComplexArray, *, ratio: bool = False
                                ) -> np.ndarray:
        r"""(e,) weights G with :math:`\nabla_f E = 2 L_G f`: the gradient of E_beta (2.3).

        E_beta is a function of the squared image edge lengths ``sq`` alone:
        E_D = w_D . sq / 2, E_S = sq^T K sq / 2 (K the stretch matrix,
        `stretch_weights` = K sq) and ||L_S||_F^2 = 2 |K sq|^2 + |A K sq|^2 (A the
        incidence matrix), so G = dE/dsq, and ``d sq_e / d f_i = 2 (f_i - f_j)``
        gives the Laplacian form. With `ratio` it is the gradient of E_S alone
        (the scale-free stretch energy with the boundary, and so |f(M)|, fixed, up
        to a positive factor).
        """
        sq = self.edge_sq(z)
        ws = self.stretch_weights(z, sq)
        grad_s = ws  # dE_S / dsq = (K + K^T) sq / 2 = K sq (`_stretch_matrix`: K is symmetric)
        if ratio:
            return grad_s
        g = (1.0 - beta) / (2.0 * self.norm_d) * self.w_d
        if beta == 0.0:
            return g
        d = self.degree(ws)
        ns = self.norm(ws)
        es = 0.5 * float(np.dot(ws, sq))
        dn = np.asarray(self._stretch @ (2.0 * ws + self._incidence.T @ d)) / ns
        return g + beta * (grad_s / ns - es / ns ** 2 * dn)

    def solve_pinned(self, w: np.ndarray, rhs: np.ndarray, pinned: int) -> ComplexArray:
        """(n,) complex solution of ``L f = rhs[:, 0] + i rhs[:, 1]`` with ``f[pinned] = 0``.

        The singular Laplacian system of (2.4) (consistent when ``rhs`` sums to zero)
        with one vertex pinned: exact, and factored on the interior block's pattern,
        so it costs no symbolic analysis of its own.
        """
        keep = np.ones(self.n, dtype=bool)
        keep[pinned] = False
        self.interior.factor_subset(w, self.degree(w), keep)
        X = self.interior.pattern.solve(np.where(keep[:, None], rhs, 0.0))  # both parts at once
        out = X[:, 0] + 1j * X[:, 1]
        out[pinned] = 0.0
        return out

    def solve_boundary(self, w: np.ndarray, z: ComplexArray, *, factor: bool = True,
                       invert: bool = False) -> ComplexArray:
        """(b,) solution of ``L_BB x = -L_BI z_I`` (``-L_BI / conj(z_I)`` if `invert`)."""
        if factor:
            self.boundary.factor(w, self.degree(w))
        return self.boundary.solve_from(w, z, invert=invert)


def to_complex(uv: np.ndarray) -> ComplexArray:
    return np.ascontiguousarray(uv[:, 0]) + 1j * np.ascontiguousarray(uv[:, 1])


def to_uv(z: ComplexArray) -> np.ndarray:
    return np.column_stack([z.real, z.imag])
