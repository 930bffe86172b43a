"""Explicit, opt-in repairs. Nothing in bemap calls these silently."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bemap._typing import IndexArray
from bemap.mesh.core import TriMesh

__all__ = ["Repaired", "default_puncture_vertex", "puncture", "remove_ears", "remove_unreferenced"]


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


def default_puncture_vertex(mesh: TriMesh) -> int:
    """The vertex `puncture` removes when none is named: the lowest one along y.

    Scanned heads and avatars are y-up (glTF, Blender's and most scanners' exports),
    so this is the bottom of the neck, the point whose neighbourhood a disk map
    stretches most and a face application needs least.
    """
    return int(np.argmin(mesh.vertices[:, 1]))


def puncture(mesh: TriMesh, *, vertex: int | None = None, rings: int = 1) -> Repaired:
    """Open a closed genus-0 surface into a disk: remove the faces within `rings` rings of
    `vertex` (and the vertices left in no face), keeping the order of all the others.

    A disk map of the result sends the hole's rim to the unit circle: the surface
    near the puncture is the most distorted part of the map, so puncture where the
    map matters least (the default is `default_puncture_vertex`).

    Parameters
    ----------
    mesh : TriMesh
        A closed, connected surface of genus 0 (Euler characteristic 2).
    vertex : int, optional
        The vertex to cut out (default: `default_puncture_vertex`).
    rings : int, optional
        How many rings of faces around it to remove (1: its own fan).

    Returns
    -------
    Repaired
        ``kept_vertices`` maps the output's vertices back to the input's.

    Raises
    ------
    NotADiskError
        If `mesh` has a boundary already, several components or handles, or the
        removed faces do not leave a disk (`require_disk`'s message says why).
    ValueError
        A bad `vertex` or `rings`.

    Examples
    --------
    >>> import numpy as np
    >>> V = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0], [0, 0, -1.0]])
    >>> F = [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1], [5, 2, 1], [5, 3, 2], [5, 4, 3],
    ...      [5, 1, 4]]
    >>> r = puncture(TriMesh(V, F), vertex=5)        # an octahedron open at its bottom
    >>> r.mesh.n_vertices, r.mesh.n_faces, r.kept_vertices.tolist()
    (5, 4, [0, 1, 2, 3, 4])
    """
    from bemap.errors import NotADiskError
    from bemap.mesh.checks import require_disk
    from bemap.mesh.topology import connected_components

    if isinstance(rings, bool) or not isinstance(rings, int | np.integer) or rings < 1:
        raise ValueError(f"rings must be an integer >= 1, got {rings!r}")
    if vertex is None:
        vertex = default_puncture_vertex(mesh)
    if isinstance(vertex, bool) or not isinstance(vertex, int | np.integer) \
            or not 0 <= vertex < mesh.n_vertices:
        raise ValueError(f"vertex must be a vertex index in [0, {mesh.n_vertices}), got "
                         f"{vertex!r}")
    if np.any(mesh.edge_face_counts == 1):
        raise NotADiskError("expected a closed surface to puncture, found one with a boundary "
                            "already; map it as it is (or --fill-holes)")
    n_comp, _ = connected_components(mesh)
    chi = mesh.euler_characteristic
    if n_comp != 1 or chi != 2:
        raise NotADiskError(f"expected a closed surface of genus 0 (one component, Euler "
                            f"characteristic 2), found {n_comp} component(s) with "
                            f"characteristic {chi}; a puncture opens a sphere, not a torus: "
                            "cut the handles first")
    near = np.zeros(mesh.n_vertices, dtype=bool)
    near[int(vertex)] = True
    E = mesh.edges
    for _ in range(rings - 1):
        hit = near[E[:, 0]] | near[E[:, 1]]
        near[E[hit].ravel()] = True
    remove = np.asarray(near[mesh.faces].any(axis=1), dtype=bool)
    if remove.all():
        raise NotADiskError(f"a puncture of {rings} rings at vertex {vertex} removes every "
                            "face; use fewer rings")
    out = _subset(mesh, ~remove)
    require_disk(out.mesh)
    return out
