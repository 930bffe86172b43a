"""Explicit hole filling: make a genus-0 surface with several boundary loops into a disk.

The outer loop is kept; every other loop is closed by a patch of concentric
rings (six vertices fewer per ring, the density of a hexagonal disk) whose
positions are faired by a biharmonic solve with all original vertices fixed, so
the patch continues the surface smoothly. Original vertices and faces keep their
indices; the added ones are appended and recorded.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from bemap._typing import FloatArray, IndexArray
from bemap.errors import NotADiskError, SolverError
from bemap.mesh.checks import require_manifold
from bemap.mesh.core import TriMesh
from bemap.mesh.topology import boundary_loops, uniform_laplacian
from bemap.solvers.sparse import factor_spd

__all__ = ["FilledMesh", "fill_holes", "loop_lengths"]


@dataclass(frozen=True)
class FilledMesh:
    """A mesh with its holes filled.

    Attributes
    ----------
    mesh : TriMesh
        The filled surface: the input's vertices and faces first, unchanged.
    outer_loop : (b,) int array
        The boundary loop that was kept.
    filled_loops : list of (k_i,) int arrays
        The loops that were closed.
    n_original_vertices, n_original_faces : int
        Vertices ``>= n_original_vertices`` and faces ``>= n_original_faces`` were added.
    """

    mesh: TriMesh
    outer_loop: IndexArray
    filled_loops: list[IndexArray]
    n_original_vertices: int
    n_original_faces: int

    @property
    def added_vertices(self) -> IndexArray:
        return np.arange(self.n_original_vertices, self.mesh.n_vertices, dtype=np.int64)

    @property
    def added_faces(self) -> IndexArray:
        return np.arange(self.n_original_faces, self.mesh.n_faces, dtype=np.int64)

    @property
    def original_mesh(self) -> TriMesh:
        """The input's own vertices and faces (the patches dropped)."""
        return TriMesh(self.mesh.vertices[: self.n_original_vertices],
                       self.mesh.faces[: self.n_original_faces])

    def trim(self, per_vertex: np.ndarray) -> np.ndarray:
        """The rows of a per-vertex array of the filled mesh that belong to the input.

        Parameters
        ----------
        per_vertex : (n_filled, ...) array
            Values on the filled mesh's vertices (a map's uv, registered positions).

        Returns
        -------
        (n_original_vertices, ...) array

        Raises
        ------
        ValueError
            If `per_vertex` does not have one row per vertex of the filled mesh.
        """
        a = np.asarray(per_vertex)
        if a.shape[:1] != (self.mesh.n_vertices,):
            raise ValueError(f"expected one row per filled vertex ({self.mesh.n_vertices}), "
                             f"got shape {a.shape}")
        return a[: self.n_original_vertices]

    @classmethod
    def unfilled(cls, mesh: TriMesh, outer_loop: IndexArray) -> FilledMesh:
        """A mesh with nothing to fill (one loop): the same interface, no patches."""
        return cls(mesh, np.asarray(outer_loop), [], mesh.n_vertices, mesh.n_faces)


def loop_lengths(vertices: FloatArray, loops: list[IndexArray]) -> FloatArray:
    """(k,) 3D length of each closed loop."""
    V = np.asarray(vertices)
    return np.array([np.linalg.norm(V[np.roll(lp, -1)] - V[lp], axis=1).sum() for lp in loops])


def _strip(A: IndexArray, B: IndexArray) -> np.ndarray:
    """Triangles between ring A (outer, as the hole loop runs) and ring B (inner, same sense).

    Oriented for a hole whose loop A runs with the existing faces: the patch
    traverses A's edges backwards. Vectorised merge of the two rings' parameters.
    """
    a, b = len(A), len(B)
    if b == 1:
        ia = np.arange(a)
        return np.column_stack([A[(ia + 1) % a], A[ia], np.full(a, B[0])])
    keys = np.concatenate([(np.arange(a) + 1.0) / a, (np.arange(b) + 0.5) / b])
    order = np.argsort(keys, kind="stable")
    is_a = order < a
    i: IndexArray = np.cumsum(is_a) - is_a
    j: IndexArray = np.cumsum(~is_a) - ~is_a
    ta = np.column_stack([A[(i + 1) % a], A[i % a], B[j % b]])
    tb = np.column_stack([A[i % a], B[j % b], B[(j + 1) % b]])
    return np.where(is_a[:, None], ta, tb)


def _resample(P: FloatArray, t: FloatArray) -> FloatArray:
    """Points at parameters t in [0, 1) along the closed polyline P (by vertex index)."""
    k = len(P)
    s = t * k
    i = np.floor(s).astype(np.int64) % k
    f = (s - np.floor(s))[:, None]
    return (1 - f) * P[i] + f * P[(i + 1) % k]


def fill_holes(mesh: TriMesh, *, outer_vertex: int | None = None, keep_outer: bool = True
               ) -> FilledMesh:
    """Close every boundary loop but the outer one (or every loop) with a faired patch.

    Parameters
    ----------
    mesh : TriMesh
        A manifold, consistently oriented surface with at least one boundary loop.
    outer_vertex : int, optional
        A vertex on the loop to keep. Default: the longest loop (3D length).
    keep_outer : bool, optional
        False: close every loop, the outer one too; the result is a closed surface, to
        be opened where the user chooses (`bemap.cut_seam`, `bemap.puncture`), and
        ``outer_loop`` is empty.

    Returns
    -------
    FilledMesh

    Raises
    ------
    MeshError
        From `require_manifold`.
    NotADiskError
        If the mesh is closed, or `outer_vertex` is on no boundary loop.
    SolverError
        If the fairing solve fails.

    Examples
    --------
    >>> from bemap.mesh.repair import remove_unreferenced
    >>> from bemap.shapes import planar_disk
    >>> disk = planar_disk(6)
    >>> ring = ~(disk.faces == 0).any(axis=1)              # drop the centre fan: a hole
    >>> holed = remove_unreferenced(TriMesh(disk.vertices, disk.faces[ring])).mesh
    >>> filled = fill_holes(holed)
    >>> len(filled.filled_loops), filled.mesh.euler_characteristic
    (1, 1)
    """
    require_manifold(mesh)
    loops = boundary_loops(mesh)
    if not loops:
        raise NotADiskError("expected at least one boundary loop, found a closed surface; "
                            "open it first (--puncture, bemap.puncture)")
    if not keep_outer:
        if outer_vertex is not None:
            raise ValueError("outer_vertex names the loop to keep: not with keep_outer=False")
        keep = -1
    elif outer_vertex is None:
        keep = int(np.argmax(loop_lengths(mesh.vertices, loops)))
    else:
        hits = [k for k, lp in enumerate(loops) if outer_vertex in lp]
        if not hits:
            raise NotADiskError(f"expected outer_vertex on a boundary loop, vertex {outer_vertex} "
                                f"is on none of the {len(loops)} loops")
        keep = hits[0]
    holes = [lp for k, lp in enumerate(loops) if k != keep]
    V = [np.asarray(mesh.vertices)]
    F = [np.asarray(mesh.faces)]
    n = mesh.n_vertices
    for loop in holes:  # loop over boundary loops (allowed: O(#loops))
        P = mesh.vertices[loop]
        k = len(loop)
        sizes = [k]
        while sizes[-1] > 6 and sizes[-1] - 6 >= 3:  # innermost ring: 3 to 8 vertices
            sizes.append(sizes[-1] - 6)
        rings = [loop]
        centre = P.mean(axis=0)
        R = len(sizes)
        for r, size in enumerate(sizes[1:], start=1):
            s = r / R
            t = (np.arange(size) + 0.5 * r) / size
            ring_pos = (1 - s) * _resample(P, t % 1.0) + s * centre
            idx = np.arange(n, n + size)
            n += size
            V.append(ring_pos)
            rings.append(idx)
        if k > 3:
            V.append(centre[None, :])
            rings.append(np.array([n]))
            n += 1
            F.extend(_strip(rings[q], rings[q + 1]) for q in range(len(rings) - 1))
        else:
            F.append(loop[::-1][None, :])
    Vall = np.vstack(V)
    Fall = np.vstack(F).astype(np.int64)
    n0 = mesh.n_vertices
    if n > n0:
        Vall = _fair(Vall, Fall, n0)
    filled = TriMesh(Vall, Fall)
    outer = boundary_loops(filled)
    kept = outer[0] if outer else (loops[keep] if keep >= 0 else np.zeros(0, dtype=np.int64))
    return FilledMesh(filled, kept, holes, n0, mesh.n_faces)


def _fair(V: FloatArray, F: np.ndarray, n_fixed: int) -> FloatArray:
    """Biharmonic fairing (uniform Laplacian squared) of vertices >= n_fixed."""
    n = len(V)
    L = uniform_laplacian(TriMesh(V, F))
    # rows of L that touch a new vertex are enough: (L^T L)_{NN} x_N = -(L^T L)_{NO} x_O
    free = np.arange(n_fixed, n)
    touched = np.unique(np.concatenate([free, L[free].indices]))
    Lt = L[touched]
    M = sp.csr_array(Lt.T @ Lt)
    rhs = -(M[free][:, :n_fixed] @ V[:n_fixed])
    try:
        X = factor_spd(M[free][:, free]).solve(np.asarray(rhs))
    except SolverError as exc:
        raise SolverError(f"hole fairing solve failed: {exc}") from exc
    out = V.copy()
    out[free] = X
    return out
