"""Distortion metrics of Section 4 and triangle quality of Section 5.1."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.errors import InvalidMeshArrayError
from bemap.mesh.core import TriMesh, corner_coordinates, extreme_exponent, unit_scaled
from bemap.operators.geometry import (
    angle_differences,
    fold_faces,
    signed_areas,
    vertex_area_ratios,
)

__all__ = [
    "angle_distortion",
    "area_ratios",
    "distortion_summary",
    "folded_faces",
    "triangle_quality",
]


def _check_uv(mesh: TriMesh, uv: FloatArray) -> FloatArray:
    U = np.asarray(uv, dtype=np.float64)
    if U.ndim != 2 or U.shape != (mesh.n_vertices, 2):
        raise InvalidMeshArrayError(
            f"expected uv of shape ({mesh.n_vertices}, 2) (one 2D point per vertex), got "
            f"{U.shape}; the map must belong to this mesh")
    if not np.isfinite(U).all():
        bad = np.flatnonzero(~np.isfinite(U).all(axis=1))
        raise InvalidMeshArrayError(
            f"expected finite uv, found {bad.size} vertices with NaN/inf, first: "
            f"{bad[:5].tolist()}", vertices=bad)
    return U


def angle_distortion(mesh: TriMesh, uv: FloatArray) -> FloatArray:
    """(m, 3) angle difference (4.1) in degrees at every corner, unsigned angles.

    Raises
    ------
    InvalidMeshArrayError
        If `uv` has the wrong shape or non-finite values.

    Examples
    --------
    >>> m = TriMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    >>> float(angle_distortion(m, m.vertices[:, :2]).max())
    0.0
    """
    U = _check_uv(mesh, uv)
    mesh = unit_scaled(mesh)   # the same angles; no overflow for a mesh in units of 1e100
    return np.degrees(angle_differences(mesh.corner_angles, U, mesh.faces))


def area_ratios(mesh: TriMesh, uv: FloatArray) -> FloatArray:
    """(n,) area ratio (4.2) per vertex over its 1-ring, with normalised total areas.

    Raises
    ------
    InvalidMeshArrayError
        If `uv` has the wrong shape or non-finite values.
    """
    U = _check_uv(mesh, uv)
    if not np.abs(signed_areas(U, mesh.faces)).sum() > 0:
        warnings.warn("the map has zero total area (all its triangles are degenerate): the "
                      "area ratios are undefined (NaN, null in JSON)", RuntimeWarning,
                      stacklevel=2)
        return np.full(mesh.n_vertices, np.nan)
    mesh = unit_scaled(mesh)   # the same ratios; no overflow for a mesh in units of 1e100
    return vertex_area_ratios(mesh.vertices, mesh.faces, U)


def folded_faces(mesh: TriMesh, uv: FloatArray) -> IndexArray:
    """Indices of faces with signed area <= 0 relative to the whole map's orientation."""
    return fold_faces(_check_uv(mesh, uv), mesh.faces)


def triangle_quality(vertices: FloatArray, faces: IndexArray) -> tuple[FloatArray, FloatArray]:
    """Triangle quality Q (5.1): ``||(l1, l2, l3) - mean(l)||_2`` per face, and Q / mean(l).

    0 for an equilateral triangle.

    Returns
    -------
    Q : (m,) float array
        In mesh length units.
    Qrel : (m,) float array
        Scale-free.
    """
    P = corner_coordinates(vertices, faces)
    L = []
    for c in range(3):   # edge c runs from corner c to corner c + 1
        d = [qd - pd for qd, pd in zip(P[(c + 1) % 3], P[c], strict=True)]
        sq = d[0] * d[0]
        for x in d[1:]:
            sq += x * x
        L.append(np.sqrt(sq))
    mean = (L[0] + L[1] + L[2]) / 3.0
    r = [x - mean for x in L]
    Q = np.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    return Q, Q / mean


def distortion_summary(mesh: TriMesh, uv: FloatArray, *, boundary: IndexArray | None = None
                       ) -> dict[str, Any]:
    """The numbers of Table 4.1 and more, as a JSON-ready dict.

    Keys: ``angle_mean``, ``angle_sd`` (degrees, SD with ddof 1), ``area_mean``,
    ``area_sd``, ``folds``, ``log_area_mean`` (mean abs log area ratio),
    ``quality_mean``, ``quality_rel_mean`` (Q (5.1) of the map's image triangles,
    in disk units, and scale-free), ``mesh_quality_mean``, ``mesh_quality_rel_mean``
    (Q of the input mesh itself: the same for every map of it), and, when
    `boundary` is given, ``boundary_radius_min``, ``boundary_radius_max``,
    ``boundary_centre``.

    Raises
    ------
    InvalidMeshArrayError
        If `uv` has the wrong shape or non-finite values.
    """
    ang = angle_distortion(mesh, uv)
    ar = area_ratios(mesh, uv)
    with np.errstate(invalid="ignore", divide="ignore"):
        Q, Qr = triangle_quality(np.asarray(uv, dtype=np.float64), mesh.faces)
    e = extreme_exponent(mesh)   # Q of a mesh in units of 1e200 without overflow
    Q3, Q3r = triangle_quality(unit_scaled(mesh).vertices, mesh.faces)
    Q3 = np.ldexp(Q3, e)
    out: dict[str, Any] = {
        "angle_mean": float(ang.mean()),
        "angle_sd": float(ang.std(ddof=1)) if ang.size > 1 else 0.0,
        "area_mean": float(ar.mean()),
        "area_sd": float(ar.std(ddof=1)) if ar.size > 1 else 0.0,
        "log_area_mean": float(np.abs(np.log(np.maximum(ar, 1e-300))).mean()),
        "folds": int(folded_faces(mesh, uv).size),
        "quality_mean": float(Q.mean()),
        "quality_rel_mean": float(Qr.mean()),
        "mesh_quality_mean": float(Q3.mean()),
        "mesh_quality_rel_mean": float(Q3r.mean()),
    }
    if boundary is not None:
        r = np.linalg.norm(np.asarray(uv)[boundary], axis=1)
        out["boundary_radius_min"] = float(r.min())
        out["boundary_radius_max"] = float(r.max())
        out["boundary_centre"] = float(np.linalg.norm(np.asarray(uv)[boundary].mean(axis=0)))
    return out
