"""Geodesic distance on a triangle mesh."""

from __future__ import annotations

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.errors import require_extra
from bemap.mesh.core import TriMesh

__all__ = ["geodesic_distance"]


def geodesic_distance(mesh: TriMesh, sources: IndexArray) -> FloatArray:
    """(n,) geodesic distance to the nearest of the `sources` vertices.

    Fast marching on the triangles (potpourri3d, geometry-central): exactly 0 at
    every source, first-order accurate elsewhere. The heat method was tried first:
    with thousands of source vertices it left them at up to 1.5 cm from themselves
    on the ICT head.

    Raises
    ------
    MissingExtraError
        Without potpourri3d (``pip install 'bemap[fuse]'``).

    Examples
    --------
    >>> from bemap.shapes import planar_disk
    >>> m = planar_disk(12)
    >>> d = geodesic_distance(m, np.array([0]))       # vertex 0 is the centre
    >>> bool(abs(d - np.linalg.norm(m.vertices, axis=1)).max() < 0.05)
    True
    """
    require_extra("potpourri3d", "fuse", "geodesic distance (face fusion)")
    import potpourri3d as pp3d

    solver = pp3d.MeshFastMarchingDistanceSolver(mesh.vertices, mesh.faces)
    # potpourri3d takes each source as a one-point curve of (vertex, no barycentrics)
    curves: list[list[tuple[int, list[float]]]] = [
        [(int(v), [])] for v in np.asarray(sources).ravel()]
    d = np.asarray(solver.compute_distance(curves, [], False)).ravel()
    return np.maximum(d, 0.0)
