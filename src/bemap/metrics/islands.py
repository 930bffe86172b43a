"""Scoring a seamed map: texture coordinates per face corner, island by island.

The maps people compare (Blender's unwrap, xatlas, another tool's atlas, bemap's own
``--islands`` output) give each face corner its own UV: a vertex on a seam has one per
side. An island is a connected set of faces whose shared corners agree in position and
UV; each is scored as a map of its own (`distortion_summary`), and the totals are
area-weighted over islands.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.errors import InvalidMeshArrayError
from bemap.mesh.core import TriMesh
from bemap.mesh.topology import connected_components
from bemap.mesh.weld import near_groups
from bemap.metrics.distortion import distortion_summary
from bemap.operators.geometry import signed_areas

__all__ = ["ISLAND_MEASURES", "island_totals", "match_corner_uv", "score_corner_map"]

#: the per-island measures that `island_totals` weights by surface area
ISLAND_MEASURES = ("angle_mean", "angle_sd", "area_mean", "area_sd", "log_area_mean")


def island_totals(islands: list[dict[str, Any]]) -> dict[str, Any]:
    """Area-weighted means of `ISLAND_MEASURES` over islands (each with a ``surface_area``),
    the folds summed.

    Examples
    --------
    >>> island_totals([{"surface_area": 3.0, "angle_mean": 1.0, "folds": 1},
    ...                {"surface_area": 1.0, "angle_mean": 5.0, "folds": 0}])["angle_mean"]
    2.0
    """
    w = np.array([isl["surface_area"] for isl in islands], dtype=np.float64)
    out: dict[str, Any] = {}
    for key in ISLAND_MEASURES:
        vals = np.array([np.nan if isl.get(key) is None else isl[key] for isl in islands],
                        dtype=np.float64)
        out[key] = float(np.average(vals, weights=w)) if np.isfinite(vals).all() else None
    out["folds"] = int(sum(isl["folds"] for isl in islands))
    return out


#: corners closer than this (a fraction of the surface's and the map's extents) are one:
#: tools store a UV per face corner, and two corners of one vertex may differ in the last
#: bits (Blender's PLY export: 1 float32 ulp) where there is no seam
CORNER_TOLERANCE = 1e-6


def _uv_islands(mesh: TriMesh, corner_uv: FloatArray) -> tuple[TriMesh, FloatArray, IndexArray]:
    """The mesh cut along its seams: one vertex per (position, UV) pair, and its UVs.

    Positions, not vertex indices: a file split at sharp edges only (glTF's flat shading)
    has two vertices where its map has one. Pairs within `CORNER_TOLERANCE` are one.
    """
    C = corner_uv.reshape(-1, 2)
    P = mesh.vertices[mesh.faces.reshape(-1)]
    span_p = float(np.linalg.norm(np.ptp(P, axis=0))) or 1.0
    span_uv = float(np.linalg.norm(np.ptp(C, axis=0))) or 1.0
    label, corner = near_groups(np.column_stack([P / span_p, C / span_uv]), CORNER_TOLERANCE)
    cut = TriMesh(P[corner], label.reshape(-1, 3))
    return cut, C[corner], mesh.faces.reshape(-1)[corner]


def _seam_points(cut: TriMesh) -> int:
    """Vertices of the surface with more than one UV (by position: vertices that coincide
    count once)."""
    _, counts = np.unique(cut.vertices, axis=0, return_counts=True)
    return int((counts > 1).sum())


def score_corner_map(mesh: TriMesh, corner_uv: FloatArray) -> dict[str, Any]:
    """Angle and area distortion of a map given per face corner, island by island.

    Parameters
    ----------
    mesh : TriMesh
        The surface.
    corner_uv : (m, 3, 2) float array
        The texture coordinates at each corner of each face (any affine texture space:
        the measures are scale-free).

    Returns
    -------
    dict
        ``islands`` (per island: ``island``, ``n_faces``, ``n_vertices``,
        ``surface_area``, ``uv_area``, ``texel_density`` (its UV area per surface area,
        relative to the whole map's), and the keys of `distortion_summary`), the
        area-weighted totals (`island_totals`), ``n_islands``, ``seam_vertices`` (points
        of the surface with more than one UV) and ``texel_density_sd``.

    Raises
    ------
    InvalidMeshArrayError
        A `corner_uv` of the wrong shape or with NaN / inf.

    Examples
    --------
    Two triangles of a square, unwrapped as two islands side by side:

    >>> m = TriMesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]])
    >>> C = np.array([[[0, 0], [.4, 0], [.4, .4]], [[.6, 0], [1, .4], [.6, .4]]])
    >>> s = score_corner_map(m, C)
    >>> s["n_islands"], s["seam_vertices"], round(s["angle_mean"], 6), s["folds"]
    (2, 2, 0.0, 0)
    """
    C = np.asarray(corner_uv, dtype=np.float64)
    if C.shape != (mesh.n_faces, 3, 2):
        raise InvalidMeshArrayError(f"expected corner UVs of shape ({mesh.n_faces}, 3, 2), "
                                    f"got {C.shape}; the map must belong to this mesh")
    if not np.isfinite(C).all():
        bad = np.flatnonzero(~np.isfinite(C).all(axis=(1, 2)))
        raise InvalidMeshArrayError(f"expected finite UVs, found {bad.size} faces with NaN/inf, "
                                    f"first: {bad[:5].tolist()}", faces=bad)
    cut, uv, _ = _uv_islands(mesh, C)
    count, labels = connected_components(cut)
    total_surface = float(mesh.double_areas.sum() / 2)
    total_uv = float(np.abs(signed_areas(C.reshape(-1, 2), np.arange(3 * mesh.n_faces)
                                          .reshape(-1, 3))).sum() / 2)
    islands = []
    for k in range(count):
        faces = np.flatnonzero(labels == k)
        F = cut.faces[faces]
        verts = np.unique(F)
        local = TriMesh(cut.vertices[verts], np.searchsorted(verts, F))
        s = distortion_summary(local, uv[verts])
        area = float(local.double_areas.sum() / 2)
        uv_area = float(np.abs(signed_areas(uv[verts], local.faces)).sum() / 2)
        s.update(island=k, n_faces=int(faces.size), n_vertices=int(verts.size),
                 surface_area=area, uv_area=uv_area,
                 texel_density=(uv_area / area) / (total_uv / total_surface)
                 if total_uv > 0 and area > 0 else None)
        islands.append(s)
    out: dict[str, Any] = {"n_islands": count, "islands": islands,
                           "seam_vertices": _seam_points(cut)}
    out.update(island_totals(islands))
    dens = np.array([isl["texel_density"] or np.nan for isl in islands])
    w = np.array([isl["surface_area"] for isl in islands])
    out["texel_density_sd"] = float(np.sqrt(np.average((dens - 1) ** 2, weights=w))) \
        if np.isfinite(dens).all() else None
    return out


def match_corner_uv(mesh: TriMesh, vertices: FloatArray, faces: IndexArray,
                    corner_uv: FloatArray) -> tuple[FloatArray, IndexArray]:
    """Carry another file's corner UVs onto `mesh`'s faces by their corner positions.

    A map written by another tool, or by bemap after a weld, a kept part or a seam,
    has its own vertex numbering; its faces are `mesh`'s faces all the same, corner for
    corner in space. Positions are compared in float32 (what PLY and glTF store).

    Parameters
    ----------
    mesh : TriMesh
    vertices : (n', 3) float array
    faces : (m', 3) int array
        The map file's surface.
    corner_uv : (m', 3, 2) float array
        Its UVs at its faces' corners.

    Returns
    -------
    corner_uv : (k, 3, 2) float array
        UVs on the faces of `mesh` the map covers, in `mesh`'s corner order.
    covered : (k,) int array
        Those faces of `mesh`, increasing.

    Raises
    ------
    InvalidMeshArrayError
        A face of the map that is no face of `mesh` (their count and the first).
    """
    def keys(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A rotation-free key per face (its corners from the smallest one on) and the
        rotation that made it."""
        P32 = np.ascontiguousarray(P.astype(np.float32))
        rows = P32.view(np.dtype((np.void, 12))).reshape(len(P), 3)
        flat = np.unique(rows.ravel(), return_inverse=True)[1].reshape(len(P), 3)
        shift = np.argmin(flat, axis=1)
        idx = (shift[:, None] + np.arange(3)) % 3
        return np.take_along_axis(P32, idx[:, :, None], axis=1).reshape(len(P), 9), shift

    a, sa = keys(mesh.vertices[mesh.faces])
    b, sb = keys(np.asarray(vertices, dtype=np.float64)[np.asarray(faces)])
    both = np.concatenate([a, b]).view(np.dtype((np.void, 36))).ravel()
    _, inv = np.unique(both, return_inverse=True)
    ia, ib = inv[: len(a)], inv[len(a):]
    lookup = np.full(int(inv.max()) + 1, -1, dtype=np.int64)
    lookup[ia] = np.arange(len(a))
    target = lookup[ib]
    missing = np.flatnonzero(target < 0)
    if missing.size:
        raise InvalidMeshArrayError(
            f"expected the map's faces to be this mesh's, found {missing.size} of its "
            f"{len(b)} faces that are not (first: face {int(missing[0])}); score a map "
            "against the mesh it was made from (with the same repairs)", faces=missing)
    # the map's corner j of a face is the mesh's corner (j - sb + sa) of the matched face
    out = np.zeros((mesh.n_faces, 3, 2))
    j = np.arange(3)
    src = (j[None, :] + sb[:, None] - sa[target][:, None]) % 3
    out[target] = np.take_along_axis(np.asarray(corner_uv, dtype=np.float64),
                                     src[:, :, None], axis=1)
    covered = np.unique(target)
    return out[covered], covered
