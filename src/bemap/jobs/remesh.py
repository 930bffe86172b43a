"""``bemap remesh`` and the batch's ``remesh`` task: fill holes, map, remesh, compare, report."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from bemap.applications.remesh import RIMS, remesh, remesh_quality
from bemap.jobs.holes import fill_report, prepare_holes
from bemap.mesh.core import TriMesh
from bemap.parameterization import DiskMap, check_method_options, parameterize_disk

__all__ = ["RemeshJob", "remesh_job"]

#: the maps ``--compare`` remeshes with, besides the one asked for
COMPARED = ("conformal", "balanced", "equiareal")


@dataclass(frozen=True)
class RemeshJob:
    """A remeshed surface, the map it came through, and its report.

    Attributes
    ----------
    mesh : TriMesh
        The remesh: a uniform disk lattice pulled back to the surface.
    result : DiskMap
        The map of the input (of the filled input when holes were filled).
    report : dict
        ``method``, ``beta``, ``raw`` (triangle quality of the surface mapped), ``remesh``
        (of `mesh`), ``compare`` (one entry per other map with `compare`, else empty) and
        the hole-filling keys of `bemap.jobs.fill_report`.
    meshes : dict of str to TriMesh
        The surface mapped (``"raw"``) and every remesh, keyed by a label that names the
        map and its beta (what ``--plot`` draws).
    """

    mesh: TriMesh
    result: DiskMap
    report: dict[str, Any]
    meshes: dict[str, TriMesh] = field(default_factory=dict)


def map_label(result: DiskMap) -> str:
    """``"balanced (beta 0.264)"``: the map's method, and its beta where it has one."""
    if result.beta is None:
        return result.method
    return f"{result.method} (beta {result.beta:.3f})"


def remesh_job(mesh: TriMesh, method: str = "balanced", *, vertices: int | None = None,
               rim: str = "lattice", compare: bool = False, fill_holes: bool = False,
               outer_vertex: int | None = None, log: Callable[[str], None] | None = None,
               **options: Any) -> RemeshJob:
    """Remesh a user's mesh the way ``bemap remesh`` does (Section 5.1).

    Parameters
    ----------
    mesh : TriMesh
        As read (and repaired).
    method : str, optional
        A registered method (`bemap.parameterization.METHODS`).
    vertices : int, optional
        Lattice vertices over the whole disk (default: the input's count).
    rim : {"lattice", "circle"}, optional
        The remesh's outline: the paper's clipped lattice (default) or the surface's own
        (`bemap.applications.remesh`).
    compare : bool, optional
        Also remesh through the other two BEM maps (their own defaults, with this call's
        ``backend`` and ``paper``) and report them.
    fill_holes : bool, optional
        Fill every boundary loop but the outer one first (`bemap.jobs.prepare_holes`).
    outer_vertex : int, optional
        With `fill_holes`: a vertex of the loop to keep.
    log : callable, optional
        Told of each step.
    **options
        The method's options (``beta``, ``backend``, ``paper``, ``callback``, ...).

    Returns
    -------
    RemeshJob

    Raises
    ------
    ValueError
        An unknown method.
    MethodOptionError
        An option the method does not take, before any work.
    BemapError
        From the filling, the map and the remesh.
    """
    check_method_options(method, options)
    if rim not in RIMS:
        raise ValueError(f"rim must be one of {RIMS}, got {rim!r}")
    say = log or (lambda _msg: None)
    target, filled = prepare_holes(mesh, fill=fill_holes, outer_vertex=outer_vertex,
                                   log=log)
    result = parameterize_disk(target, method, **options)
    main = remesh(result, n_vertices=vertices, rim=rim)
    report: dict[str, Any] = {"method": result.method, "beta": result.beta, "rim": rim,
                              "raw": remesh_quality(target),
                              "remesh": remesh_quality(main.mesh), "compare": {}}
    meshes = {"raw": target, map_label(result): main.mesh}
    if compare:
        common = {k: options[k] for k in ("backend", "paper") if k in options}
        for name in COMPARED:
            if name == method:
                continue
            other_map = parameterize_disk(target, name, **common)
            other = remesh(other_map, n_vertices=vertices, rim=rim)
            report["compare"][name] = {"beta": other_map.beta, **remesh_quality(other.mesh)}
            meshes[map_label(other_map)] = other.mesh
            say(f"remeshed with the {name} map")
    report.update(fill_report(filled))
    return RemeshJob(main.mesh, result, report, meshes)
