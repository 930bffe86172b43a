"""The immutable triangle mesh.

Corner convention (used everywhere in bemap): corner ``c`` of face ``f`` sits at
vertex ``F[f, c]`` and is opposite the edge ``(F[f, (c+1) % 3], F[f, (c+2) % 3])``.
Per-element data are plain arrays: ``(n,)`` per vertex, ``(m,)`` per face,
``(m, 3)`` per corner.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from bemap._typing import ArrayLike, FloatArray, IndexArray
from bemap.errors import InvalidMeshArrayError

__all__ = ["SAFE_EXPONENT", "TriMesh", "corner_angles", "corner_coordinates", "extreme_exponent",
           "unit_exponent", "unit_scaled"]


def unit_exponent(x: float) -> int:
    """The power of two that brings `x` to [0.5, 1): ``x * 2**-e``; 0 for 0, inf or NaN.

    Examples
    --------
    >>> unit_exponent(1e100), unit_exponent(0.75), unit_exponent(0.0)
    (333, 0, 0)
    """
    if not np.isfinite(x) or x == 0:
        return 0
    return int(np.frexp(x)[1])


#: extents within 2**-SAFE_EXPONENT .. 2**SAFE_EXPONENT square and multiply without
#: over- or underflow in double precision (with ample room); `unit_scaled` leaves them be
SAFE_EXPONENT = 60


def unit_scaled(mesh: TriMesh) -> TriMesh:
    """`mesh` scaled by a power of two to unit extent when its extent is extreme.

    Exact (a power of two changes exponents only), so every scale-free quantity
    computed on it (angles, normalised areas, bemap's maps: tested bit for bit) is
    that of `mesh`, while a surface in units of 1e100 or 1e-100 no longer over- or
    underflows in squared lengths and areas. `mesh` itself (its topology already
    computed, nothing copied) when its extent is within ``2**±SAFE_EXPONENT``.
    """
    e = extreme_exponent(mesh)
    return mesh if e == 0 else TriMesh(np.ldexp(mesh.vertices, -e), mesh.faces)


def extreme_exponent(mesh: TriMesh) -> int:
    """The power of two `unit_scaled` divides `mesh` by: 0 unless its extent is extreme."""
    e = unit_exponent(float(np.ptp(mesh.vertices, axis=0).max()))
    return e if abs(e) > SAFE_EXPONENT else 0


def corner_coordinates(vertices: FloatArray, faces: IndexArray) -> list[list[np.ndarray]]:
    """``P[c][d]``: coordinate d of corner c of every face, one contiguous (m,) array each.

    One `np.take` per corner and coordinate from contiguous columns: the values of
    ``vertices[faces[:, c], d]``, several times faster to gather and to compute with
    than ``(m, 3)`` rows (the maps measure their faces inside their loops).
    """
    V = np.asarray(vertices, dtype=np.float64)
    F = np.asarray(faces)
    X = [np.ascontiguousarray(V[:, d]) for d in range(V.shape[1])]
    return [[np.take(x, i) for x in X]
            for i in (np.ascontiguousarray(F[:, c]) for c in range(3))]


def corner_angles(vertices: FloatArray, faces: IndexArray) -> FloatArray:
    """(m, 3) unsigned interior angle (radians) at each corner, ``atan2(|a x b|, a . b)``.

    Examples
    --------
    >>> np.degrees(corner_angles(np.array([[0., 0.], [1., 0.], [0., 1.]]),
    ...                          np.array([[0, 1, 2]]))).round(6).tolist()
    [[90.0, 45.0, 45.0]]
    """
    P = corner_coordinates(vertices, faces)
    out = np.empty((P[0][0].size, 3))
    for c in range(3):
        p, q, r = P[c], P[(c + 1) % 3], P[(c + 2) % 3]
        a = [qd - pd for qd, pd in zip(q, p, strict=True)]   # the corner's two edges
        b = [rd - pd for rd, pd in zip(r, p, strict=True)]
        if len(a) == 2:
            cross = np.abs(a[0] * b[1] - a[1] * b[0])
            dot = a[0] * b[0] + a[1] * b[1]
        else:
            # np.cross, np.linalg.norm and einsum's dot (x + z, then y), bit for bit
            cx = a[1] * b[2] - a[2] * b[1]
            cy = a[2] * b[0] - a[0] * b[2]
            cz = a[0] * b[1] - a[1] * b[0]
            cross = np.sqrt(cx * cx + cy * cy + cz * cz)
            dot = a[0] * b[0] + a[2] * b[2] + a[1] * b[1]
        out[:, c] = np.arctan2(cross, dot)
    return out


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class TriMesh:
    """Triangle mesh with cached, read-only topology.

    Parameters
    ----------
    vertices : (n, 3) float array
        Vertex positions (a planar ``(n, 2)`` array is lifted to z = 0). Stored
        as a read-only float64 copy.
    faces : (m, 3) int array
        Triangles, zero-based indices into `vertices`. Order and orientation are
        kept exactly as given.

    Raises
    ------
    InvalidMeshArrayError
        If shapes or dtypes are wrong, coordinates are not finite, an index is
        out of range or a face repeats a vertex. Topology (manifoldness, disk,
        ...) is checked by the ``require_*`` functions that need it.

    Examples
    --------
    >>> mesh = TriMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    >>> mesh.n_vertices, mesh.n_faces, mesh.euler_characteristic
    (3, 1, 1)
    """

    vertices: FloatArray
    faces: IndexArray

    def __post_init__(self) -> None:
        F0 = np.asarray(self.faces)
        if F0.size and F0.dtype.kind not in "iu":
            if F0.dtype.kind == "f" and np.all(np.isfinite(F0)) and np.all(F0 == np.round(F0)):
                F0 = F0.astype(np.int64)
            else:
                raise InvalidMeshArrayError(
                    f"faces must be integer indices, got dtype {F0.dtype}; "
                    "pass an (m, 3) integer array")
        try:
            V = np.array(self.vertices, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise InvalidMeshArrayError(
                f"vertices must be an (n, 3) array of numbers: {exc}") from None
        F = np.array(F0, dtype=np.int64)
        if V.ndim != 2 or V.shape[1] not in (2, 3) or len(V) == 0:
            raise InvalidMeshArrayError(
                f"vertices must have shape (n, 3) with n >= 1, got {V.shape}")
        if V.shape[1] == 2:
            V = np.column_stack([V, np.zeros(len(V))])
        if F.ndim != 2 or F.shape[1] != 3 or len(F) == 0:
            raise InvalidMeshArrayError(
                f"faces must have shape (m, 3) with m >= 1 (triangles only), got {F.shape}")
        finite = np.isfinite(V).all(axis=1)
        if not finite.all():
            bad = np.flatnonzero(~finite)
            raise InvalidMeshArrayError(
                f"expected finite coordinates, found {bad.size} vertices with NaN/inf, "
                f"first: {bad[:5].tolist()}; fix or remove them before loading",
                vertices=bad)
        out = (F < 0) | (F >= len(V))
        if out.any():
            bad = np.flatnonzero(out.any(axis=1))
            raise InvalidMeshArrayError(
                f"expected face indices in [0, {len(V)}), found {bad.size} faces out of range "
                f"(values {F.min()}..{F.max()}), first faces: {bad[:5].tolist()}; "
                "indices must be zero-based", faces=bad)
        rep = (F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 2] == F[:, 0])
        if rep.any():
            bad = np.flatnonzero(rep)
            raise InvalidMeshArrayError(
                f"expected three distinct vertices per face, found {bad.size} faces with a "
                f"repeated index, first: {bad[:5].tolist()}; remove these collapsed faces",
                faces=bad)
        object.__setattr__(self, "vertices", _frozen(V))
        object.__setattr__(self, "faces", _frozen(F))

    @classmethod
    def from_arrays(cls, vertices: ArrayLike, faces: ArrayLike) -> TriMesh:
        """Build a validated mesh from array-likes (same as the constructor)."""
        return cls(np.asarray(vertices), np.asarray(faces))

    @property
    def n_vertices(self) -> int:
        """Number of vertices n."""
        return int(self.vertices.shape[0])

    @property
    def n_faces(self) -> int:
        """Number of faces m."""
        return int(self.faces.shape[0])

    @cached_property
    def halfedges(self) -> IndexArray:
        """(3m, 2) directed edges; row ``3*f + c`` goes ``F[f, c] -> F[f, c+1]``."""
        F = self.faces
        return _frozen(np.stack([F, np.roll(F, -1, axis=1)], axis=-1).reshape(-1, 2))

    @cached_property
    def _edge_data(self) -> tuple[IndexArray, IndexArray, IndexArray, IndexArray]:
        H = self.halfedges
        n = np.int64(self.n_vertices)
        code = np.minimum(H[:, 0], H[:, 1]) * n + np.maximum(H[:, 0], H[:, 1])
        order = np.argsort(code, kind="stable")  # one sort serves edges, twins and counts
        sc = code[order]
        start = np.concatenate([[True], sc[1:] != sc[:-1]])
        uniq = sc[start]
        inverse = np.empty(len(code), dtype=np.int64)
        inverse[order] = np.cumsum(start) - 1
        counts = np.diff(np.append(np.flatnonzero(start), len(code)))
        edges = np.column_stack([uniq // n, uniq % n]).astype(np.int64)
        return (_frozen(edges), _frozen(inverse), _frozen(counts.astype(np.int64)),
                _frozen(order.astype(np.int64)))

    @cached_property
    def halfedge_order(self) -> IndexArray:
        """(3m,) halfedges sorted by edge (stable): the halfedges of one edge are adjacent."""
        return self._edge_data[3]

    @cached_property
    def edges(self) -> IndexArray:
        """(e, 2) unique undirected edges, each row sorted ``(i < j)``."""
        return self._edge_data[0]

    @cached_property
    def halfedge_edges(self) -> IndexArray:
        """(3m,) index into `edges` of each halfedge."""
        return self._edge_data[1]

    @cached_property
    def edge_face_counts(self) -> IndexArray:
        """(e,) number of faces on each edge (1 boundary, 2 interior, >2 non-manifold)."""
        return self._edge_data[2]

    @cached_property
    def boundary_halfedges(self) -> IndexArray:
        """(b, 2) halfedges on edges with one face, in face orientation."""
        mask = self.edge_face_counts[self.halfedge_edges] == 1
        return _frozen(self.halfedges[mask].copy())

    @cached_property
    def double_areas(self) -> np.ndarray:
        """(m,) twice the area of each face, ``|(v1 - v0) x (v2 - v0)|``.

        The edges are scaled by a power of two to about unit length first and the
        areas scaled back, which is exact: a surface of any size whose areas are
        representable gets them, where the squared cross products would over- or
        underflow (a mesh in units of 1e100 or 1e-100); areas over float64's range
        are inf (`unit_scaled` gives the same surface at unit size).
        """
        V, F = self.vertices, self.faces
        p0 = np.take(V, F[:, 0], axis=0)
        a = np.take(V, F[:, 1], axis=0) - p0
        b = np.take(V, F[:, 2], axis=0) - p0
        e = unit_exponent(max(np.abs(a).max(initial=0.0), np.abs(b).max(initial=0.0)))
        if e:
            a, b = np.ldexp(a, -e), np.ldexp(b, -e)
        c = np.empty_like(a)  # the cross product, without np.cross's generic overhead
        c[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
        c[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
        c[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
        d = np.sqrt(np.einsum("ij,ij->i", c, c))
        if e:
            with np.errstate(over="ignore", under="ignore"):   # inf past 1e308: the truth
                d = np.ldexp(d, 2 * e)
        return _frozen(d)

    @cached_property
    def corner_angles(self) -> np.ndarray:
        """(m, 3) interior angle (radians) of each face at each of its corners
        (`corner_angles` of the vertices, computed once)."""
        return _frozen(corner_angles(self.vertices, self.faces))

    @cached_property
    def vertex_face_counts(self) -> IndexArray:
        """(n,) number of faces at each vertex (0 means unreferenced)."""
        return _frozen(np.bincount(self.faces.ravel(), minlength=self.n_vertices))

    @cached_property
    def boundary_mask(self) -> np.ndarray:
        """(n,) True at vertices on a boundary edge."""
        mask = np.zeros(self.n_vertices, dtype=bool)
        mask[self.boundary_halfedges.ravel()] = True
        return _frozen(mask)

    @cached_property
    def euler_characteristic(self) -> int:
        """V - E + F over referenced vertices (a disk has 1: boundary loops are not faces)."""
        n_ref = int(np.count_nonzero(self.vertex_face_counts))
        return n_ref - len(self.edges) + self.n_faces
