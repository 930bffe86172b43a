"""Polygon faces (Blender's quads, n-gons) split into triangles on reading.

A polygon becomes a fan of triangles from one corner, in file order, the vertices kept. A
quad takes its fan from the corner that no other face shares when it has one (the corner
quad of a grid): a fan from a neighbouring corner would leave that corner in one triangle
between two boundary edges, an ear of the paper's Definition 3.1. A polygon whose fan
folds over itself (a non-convex polygon fanned from the wrong side) is fanned from its next
corner instead, and refused only when every fan folds: its triangles would overlap.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.errors import MeshIOError

__all__: list[str] = []


def fan_corners(sizes: IndexArray, flat: IndexArray, vertices: FloatArray, *, name: str
                ) -> IndexArray:
    """(m, 3) positions in the flat corner list of every triangle of the polygons.

    Parameters
    ----------
    sizes : (p,) int array
        Corners of each polygon, all >= 3.
    flat : (sum(sizes),) int array
        The polygons' vertex indices, one polygon after another (already 0-based).
    vertices : (n, 3) float array
        For the fold check.
    name : str
        The file's name, for the error.

    Returns
    -------
    (m, 3) int array
        Indices into `flat` (so that per-corner data, such as OBJ ``vt`` indices, follow
        the same split): polygon j's ``sizes[j] - 2`` triangles in its place.

    Raises
    ------
    MeshIOError
        A polygon whose fan folds over (the first is named).
    """
    sizes = np.asarray(sizes, dtype=np.int64)
    start = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    if (sizes == 3).all():
        return (start[:, None] + np.arange(3)).astype(np.int64)
    # the corner each fan starts from: 0, or for a quad, the corner shared by no other face
    lead = np.zeros(len(sizes), dtype=np.int64)
    quads = np.flatnonzero(sizes == 4)
    if quads.size:
        uses = np.bincount(flat, minlength=len(vertices))
        q = flat[start[quads, None] + np.arange(4)]
        lonely = uses[q] == 1
        # a lonely corner at 1 or 3 needs the diagonal 1-3: start the fan at corner 1
        lead[quads[(lonely[:, 1] | lonely[:, 3]) & ~(lonely[:, 0] | lonely[:, 2])]] = 1
    ntri = sizes - 2
    poly = np.repeat(np.arange(len(sizes)), ntri)
    step = np.arange(int(ntri.sum())) - np.repeat(np.cumsum(ntri) - ntri, ntri) + 1
    k = sizes[poly]
    base = start[poly]
    normal = _newell_normals(sizes, start, flat, vertices)

    def fan(lead: IndexArray) -> IndexArray:
        first = lead[poly]
        return np.column_stack([base + first, base + (first + step) % k,
                                base + (first + step + 1) % k])

    T = fan(lead)
    folded = _folded_polygons(T, poly, sizes, flat, vertices, normal)
    # a fan that folds over is tried from the next corners (a non-convex polygon has a
    # corner whose fan stays inside it: the reflex one, for a quad)
    start_lead = lead.copy()
    for shift in range(1, int(sizes.max())):
        todo = folded[sizes[folded] > shift]
        if not todo.size:
            break
        lead[todo] = (start_lead[todo] + shift) % sizes[todo]
        T = fan(lead)
        folded = _folded_polygons(T, poly, sizes, flat, vertices, normal)
    if folded.size:
        raise MeshIOError(f"cannot read {name}: {folded.size} polygons are not convex and "
                          f"every fan of triangles of theirs folds over itself, first face "
                          f"{int(folded[0])} ({int(sizes[folded[0]])} corners); triangulate "
                          "them in the tool that made the file (Blender: Face > Triangulate "
                          "Faces) and export again")
    return T


def _newell_normals(sizes: IndexArray, start: IndexArray, flat: IndexArray,
                    vertices: FloatArray) -> FloatArray:
    """(p, 3) Newell's normal of every polygon: the sum over its edges of p_i x p_{i+1}."""
    if vertices.shape[1] != 3:
        return np.zeros((len(sizes), 3))
    corner = np.arange(len(flat))
    owner = np.repeat(np.arange(len(sizes)), sizes)
    nxt = np.where(corner + 1 == start[owner] + sizes[owner], start[owner], corner + 1)
    normal = np.zeros((len(sizes), 3))
    np.add.at(normal, owner, np.cross(vertices[flat], vertices[flat[nxt]]))
    return normal


def _folded_polygons(T: IndexArray, poly: IndexArray, sizes: IndexArray, flat: IndexArray,
                     vertices: FloatArray, normal: FloatArray) -> IndexArray:
    """Polygons of more than three corners with a fan triangle facing against their
    Newell normal: the fan overlaps itself."""
    many = sizes[poly] > 3
    if not many.any() or vertices.shape[1] != 3:
        return np.zeros(0, dtype=np.int64)
    A, B, C = (vertices[flat[T[:, i]]] for i in range(3))
    facing = np.einsum("ij,ij->i", np.cross(B - A, C - A), normal[poly])
    scale = np.einsum("ij,ij->i", normal[poly], normal[poly])
    return np.unique(poly[many & (facing < -1e-12 * scale)])


def polygon_file_triangles(p: Path, blocks: list[np.ndarray], vertices: FloatArray
                           ) -> np.ndarray:
    """(m, 3) triangles of polygon blocks of fixed corner counts (meshio's cell blocks)."""
    sizes = np.concatenate([np.full(len(b), b.shape[1], dtype=np.int64) for b in blocks])
    flat = np.concatenate([b.ravel() for b in blocks])
    return flat[fan_corners(sizes, flat, vertices, name=p.name)]
