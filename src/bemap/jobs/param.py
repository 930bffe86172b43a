"""``bemap param`` and the batch's ``param`` task: fill holes, map, trim, report."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from bemap._typing import FloatArray
from bemap.errors import CutSurfaceWarning
from bemap.jobs.holes import fill_report, prepare_holes
from bemap.mesh.core import TriMesh
from bemap.mesh.weld import weld_candidates
from bemap.metrics.distortion import distortion_summary
from bemap.parameterization import METHODS, DiskMap, parameterize_disk

__all__ = ["ParamJob", "map_report", "param_job"]


@dataclass(frozen=True)
class ParamJob:
    """A disk map as it is written, and its report.

    Attributes
    ----------
    mesh : TriMesh
        The surface the map is on: the input's own vertices and faces (the filled mesh
        with ``keep_filled``).
    uv : (n, 2) float array
        The map on `mesh`'s vertices.
    result : DiskMap
        The map as computed (on the filled mesh when holes were filled).
    report : dict
        `map_report` with ``n_vertices`` and ``n_faces`` of `mesh` and the hole-filling
        keys of `bemap.jobs.fill_report`.
    """

    mesh: TriMesh
    uv: FloatArray
    result: DiskMap
    report: dict[str, Any]


def param_job(mesh: TriMesh, method: str = "balanced", *, fill_holes: bool = False,
              outer_vertex: int | None = None, keep_filled: bool = False,
              log: Callable[[str], None] | None = None, warn_cuts: bool = True,
              **options: Any) -> ParamJob:
    """Map a user's mesh to the disk the way ``bemap param`` does.

    Parameters
    ----------
    mesh : TriMesh
        As read.
    method : str, optional
        A key of `bemap.parameterization.METHODS`.
    fill_holes : bool, optional
        Fill every boundary loop but the outer one first (`bemap.jobs.prepare_holes`).
    outer_vertex : int, optional
        With `fill_holes`: a vertex of the loop to keep.
    keep_filled : bool, optional
        With `fill_holes`: return the filled mesh and its whole map, patches included.
    log : callable, optional
        Told of the filling.
    warn_cuts : bool, optional
        Warn (`CutSurfaceWarning`) when the mesh is cut along coincident edges; False
        where the cut is the user's own (``--seam``).
    **options
        The method's options (``beta``, ``backend``, ``paper``, ``callback``, ...).

    Returns
    -------
    ParamJob

    Raises
    ------
    ValueError
        An unknown method, `keep_filled` or `outer_vertex` without `fill_holes`.
    MethodOptionError
        An option the method does not take (``beta`` for the conformal map).
    BemapError
        From the filling and the map.
    """
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {sorted(METHODS)}")
    if keep_filled and not fill_holes:
        raise ValueError("keep_filled keeps the patches of fill_holes: pass fill_holes=True too")
    cuts = weld_candidates(mesh) if warn_cuts else 0
    if cuts:
        warnings.warn(f"{cuts} vertices lie on open edges that coincide with other open edges: "
                      "the surface is cut there (an exporter's UV seams or sharp edges, as in "
                      "Blender's PLY and glTF files) and the map opens it along those cuts; "
                      "to map the whole surface, weld it first (--weld, bemap.weld)",
                      CutSurfaceWarning, stacklevel=2)
    target, filled = prepare_holes(mesh, fill=fill_holes, outer_vertex=outer_vertex, log=log)
    result = parameterize_disk(target, method, **options)   # the registry checks the options
    out_mesh, uv = target, result.uv
    if filled is not None and not keep_filled:   # the input's own vertices and faces
        out_mesh, uv = filled.original_mesh, filled.trim(result.uv)
    summary = distortion_summary(out_mesh, uv, boundary=result.boundary)
    report = map_report(result, summary)
    report["n_vertices"], report["n_faces"] = out_mesh.n_vertices, out_mesh.n_faces
    report.update(fill_report(filled))
    return ParamJob(out_mesh, uv, result, report)


def map_report(result: DiskMap, summary: dict[str, Any]) -> dict[str, Any]:
    """The report of one map: the keys of ``bemap param --json`` (``docs/formats.md``).

    Parameters
    ----------
    result : DiskMap
    summary : dict
        `bemap.metrics.distortion_summary` of the map as written.
    """
    info = result.info
    out: dict[str, Any] = {
        "method": result.method,
        "mode": info.get("mode"),
        "beta": result.beta,
        "energy": result.energy,
        "angle_mean": summary["angle_mean"],
        "angle_sd": summary["angle_sd"],
        "area_mean": summary["area_mean"],
        "area_sd": summary["area_sd"],
        "log_area_mean": summary["log_area_mean"],
        "folds": summary["folds"],
        "folds_before_repair": info.get("folds_bem"),
        "iterations": result.iterations,
        "energies": list(result.energies),
        "evaluations": [{"beta": e.beta, "g": e.energy, "iterations": e.iterations}
                        for e in result.evaluations],
        "beta_at_bound": info.get("beta_at_bound", False),
        "seconds": result.seconds["total"],
        "timings": result.seconds,
        "factorizations": info.get("factorizations"),
        "backend": info.get("backend"),
        "n_vertices": result.mesh.n_vertices,
        "n_faces": result.mesh.n_faces,
        "boundary_vertices": int(result.boundary.size),
        "boundary_radius_min": summary.get("boundary_radius_min"),
        "boundary_radius_max": summary.get("boundary_radius_max"),
    }
    # the same keys every time: null where a step did not run
    out["fold_repair"] = info.get("fold_repair")  # its "path": boundary | local | tutte
    out["convergence"] = info.get("convergence")
    out["arclength_fallback"] = info.get("arclength_fallback")
    out["conformal_refinement"] = info.get("conformal_refinement")
    stretch = info.get("stretch_refinement")  # its energies per step are in "energies"
    out["stretch_refinement"] = None if stretch is None else {
        k: v for k, v in stretch.items() if k != "energies"}
    out["solver_recovered"] = info.get("solver_recovered", [])
    out["note"] = info.get("note")
    return out
