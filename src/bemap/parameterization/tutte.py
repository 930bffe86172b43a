"""Tutte's embedding: the layout for disks too small for the paper's maps."""

from __future__ import annotations

import numpy as np
from scipy.sparse.linalg import spsolve

from bemap._typing import FloatArray
from bemap.mesh.checks import require_disk
from bemap.mesh.core import TriMesh
from bemap.mesh.topology import uniform_laplacian

__all__ = ["tutte_disk_map"]


def tutte_disk_map(mesh: TriMesh) -> FloatArray:
    """(n, 2) Tutte's embedding: the boundary on the unit circle by arc length, every inner
    vertex at the mean of its neighbours.

    Fold-free on every disk (Tutte's theorem: a convex boundary and positive weights); with
    no inner vertex at all the triangles are diagonals of a convex polygon. It keeps no
    angles or areas in particular: it is what an atlas uses for islands with fewer than
    three inner vertices (a strip, a cap, a single triangle), which the paper's maps do
    not take (Definition 3.1 iii).

    Raises
    ------
    MeshError
        From `bemap.require_disk`.

    Examples
    --------
    >>> V = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 0.3]]
    >>> uv = tutte_disk_map(TriMesh(V, [[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]]))
    >>> np.allclose(uv[4], 0), np.allclose(np.linalg.norm(uv[:4], axis=1), 1)
    (True, True)
    """
    loop = require_disk(mesh)
    P = mesh.vertices[loop]
    seg = np.linalg.norm(np.roll(P, -1, axis=0) - P, axis=1)
    t = 2 * np.pi * np.concatenate([[0.0], np.cumsum(seg)[:-1]]) / seg.sum()
    uv = np.zeros((mesh.n_vertices, 2))
    uv[loop] = np.column_stack([np.cos(t), np.sin(t)])
    inner = np.setdiff1d(np.arange(mesh.n_vertices), loop)
    if inner.size:
        L = uniform_laplacian(mesh).tocsr()
        rhs = -(L[inner][:, loop] @ uv[loop])
        uv[inner] = np.asarray(spsolve(L[inner][:, inner].tocsc(), rhs)).reshape(-1, 2)
    return uv
