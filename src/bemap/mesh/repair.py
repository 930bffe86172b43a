"""Explicit, opt-in repairs. Nothing in bemap calls these silently."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bemap._typing import IndexArray
from bemap.mesh.core import TriMesh

__all__ = ["Repaired", "remove_ears", "remove_unreferenced"]


@dataclass(frozen=True)
class Repaired:
    """A repaired mesh with the maps back to the input.

    Attributes
    ----------
    mesh : TriMesh
    kept_vertices : (n',) int array
        Input index of every output vertex (order is kept).
    kept_faces : (m',) int array
        Input index of every output face (order is kept).
    """

    mesh: TriMesh
    kept_vertices: IndexArray
    kept_faces: IndexArray


def _subset(mesh: TriMesh, keep_faces: np.ndarray) -> Repaired:
    F = mesh.faces[keep_faces]
    used = np.zeros(mesh.n_vertices, dtype=bool)
    used[F.ravel()] = True
    kept = np.flatnonzero(used)
    new_index = np.full(mesh.n_vertices, -1, dtype=np.int64)
    new_index[kept] = np.arange(kept.size)
    return Repaired(TriMesh(mesh.vertices[kept], new_index[F]), kept.astype(np.int64),
                    np.flatnonzero(keep_faces).astype(np.int64))


def remove_unreferenced(mesh: TriMesh) -> Repaired:
    """Drop vertices that belong to no face, keeping the order of the others.

    Examples
    --------
    >>> m = TriMesh([[0, 0, 0], [9, 9, 9], [1, 0, 0], [0, 1, 0]], [[0, 2, 3]])
    >>> r = remove_unreferenced(m)
    >>> r.mesh.n_vertices, r.kept_vertices.tolist()
    (3, [0, 2, 3])
    """
    return _subset(mesh, np.ones(mesh.n_faces, dtype=bool))


def remove_ears(mesh: TriMesh) -> Repaired:
    """Remove leaf faces whose tip vertex lies in that face only (Definition 3.1 ii).

    Repeats until no such face is left; order of the remaining vertices and
    faces is kept.

    Examples
    --------
    >>> t = np.linspace(0, 2 * np.pi, 7)[:-1]
    >>> hexagon = np.column_stack([np.cos(t), np.sin(t), 0 * t])
    >>> V = np.vstack([[0, 0, 0], hexagon, [[1.2, 0.8, 0]]])
    >>> fan = [[0, 1 + i, 1 + (i + 1) % 6] for i in range(6)]
    >>> m = TriMesh(V, fan + [[2, 1, 7]])          # face 6 is an ear at vertex 7
    >>> r = remove_ears(m)
    >>> r.kept_faces.tolist(), r.mesh.n_vertices
    ([0, 1, 2, 3, 4, 5], 7)
    """
    keep = np.ones(mesh.n_faces, dtype=bool)
    F = mesh.faces
    while True:
        counts = np.bincount(F[keep].ravel(), minlength=mesh.n_vertices)
        leaf = keep & (counts[F] == 1).any(axis=1)
        if not leaf.any() or leaf.sum() == keep.sum():
            break
        keep &= ~leaf
    return _subset(mesh, keep)
