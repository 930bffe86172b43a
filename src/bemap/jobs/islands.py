"""``bemap param --islands``: every connected piece to its own disk, packed into one texture."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.errors import BemapError, NotWellConditionedError
from bemap.jobs.param import param_job
from bemap.mesh.checks import require_referenced
from bemap.mesh.core import TriMesh
from bemap.mesh.fill import fill_holes as fill_holes_of
from bemap.mesh.repair import default_puncture_vertex, keep_faces, puncture
from bemap.mesh.topology import boundary_loops, connected_components, submesh
from bemap.metrics.distortion import distortion_summary
from bemap.metrics.islands import ISLAND_MEASURES, island_totals
from bemap.parameterization.packing import pack_disks
from bemap.parameterization.tutte import tutte_disk_map

__all__ = ["IslandsJob", "islands_job"]

@dataclass(frozen=True)
class IslandsJob:
    """Packed disk maps of every island.

    Attributes
    ----------
    mesh : TriMesh
        The surface as given (every island, vertices in order), less what punctures
        cut out.
    uv : (n, 2) float array
        Texture coordinates in [0, 1]^2, one per vertex (islands share no vertex).
    report : dict
        ``islands`` (one report per island, the keys of ``bemap param --json`` that
        measure it), ``packing`` and the area-weighted totals (`island_totals`).
    """

    mesh: TriMesh
    uv: FloatArray
    report: dict[str, Any]


def _small_or_mapped(mesh: TriMesh, method: str, *, fill_holes: bool,
                     log: Callable[[str], None] | None, **options: Any) -> Any:
    """`param_job`, or Tutte's embedding for an island with fewer than three inner vertices
    (a strip, a cap, one triangle: the paper's maps do not take them), its report saying
    so (``method`` "tutte")."""
    try:
        return param_job(mesh, method, fill_holes=fill_holes, log=log, **options)
    except NotWellConditionedError as exc:
        if "Definition 3.1 iii" not in str(exc):
            raise
    uv = tutte_disk_map(mesh)
    s = distortion_summary(mesh, uv)
    report = {key: s[key] for key in (*ISLAND_MEASURES, "folds")}
    report.update(method="tutte", beta=None, seconds=0.0, filled_loops=None)
    return SimpleNamespace(uv=uv, report=report)


def islands_job(mesh: TriMesh, method: str = "balanced", *, margin: float = 0.01,
                fill_holes: bool | str = False, puncture_closed: bool = False, up: str = "y",
                puncture_rings: int = 1,
                log: Callable[[str], None] | None = None, **options: Any) -> IslandsJob:
    """Map each connected piece of `mesh` to its own disk and pack the disks into [0, 1]^2.

    Each island is mapped as ``bemap param`` maps a mesh (`bemap.jobs.param_job`, holes
    filled first with `fill_holes`), an island with fewer than three inner vertices by
    Tutte's embedding (`bemap.parameterization.tutte.tutte_disk_map`, its ``method``
    "tutte"); `bemap.parameterization.packing.pack_disks` scales
    the disks by the square root of their surface area (even texel density) and packs
    them without overlap, `margin` apart.

    Parameters
    ----------
    mesh : TriMesh
        Every piece a disk (or a disk with holes, with `fill_holes`).
    method : str, optional
    margin : float, optional
        Gap between islands, a fraction of the texture's side.
    fill_holes : bool or "all", optional
        Fill every hole but each island's longest loop; ``"all"``: every loop of an
        island with several (a disk keeps its rim), the island then being opened by
        `puncture_closed`.
    puncture_closed : bool, optional
        Open every closed island first (`bemap.puncture` at its lowest vertex along
        `up`); the output then lacks the cut-out vertices and their faces.
    up : str, optional
        See `bemap.mesh.repair.default_puncture_vertex`.
    puncture_rings : int, optional
        Rings of faces each puncture removes.
    log : callable, optional
        Told of each island.
    **options
        The method's options.

    Returns
    -------
    IslandsJob

    Raises
    ------
    UnreferencedVerticesError
        Vertices in no face (they would have no island).
    BemapError
        An island that is not a disk: the message starts with the island's number and
        size (the exception keeps its type).
    ValueError
        A margin out of range, or islands that do not fit.
    """
    require_referenced(mesh)
    count, labels = connected_components(mesh)
    keep_face = np.ones(mesh.n_faces, dtype=bool)
    done = []
    for k in range(count):   # a loop, not a comprehension: the warnings' stacklevel
        done.append(_island(mesh, k, np.flatnonzero(labels == k), keep_face, method,
                            fill_holes=fill_holes, puncture_closed=puncture_closed, up=up,
                            puncture_rings=puncture_rings, log=log, **options))
    reports = [d.report for d in done]
    packing = pack_disks(np.array([r["surface_area"] for r in reports]), margin=margin)
    uv = np.zeros((mesh.n_vertices, 2))
    for k, d in enumerate(done):
        uv[d.vertices] = packing.place(k, d.uv)
        reports[k]["uv_centre"] = packing.centres[k].tolist()
        reports[k]["uv_radius"] = float(packing.radii[k])
    if not keep_face.all():
        kept = keep_faces(mesh, keep_face)
        mesh, uv = kept.mesh, uv[kept.kept_vertices]
    report: dict[str, Any] = {"method": method, "n_islands": count, "islands": reports,
                              "packing": {"margin": margin, "coverage": packing.coverage},
                              "n_vertices": mesh.n_vertices, "n_faces": mesh.n_faces,
                              "seconds": float(sum(r["seconds"] for r in reports))}
    report.update(island_totals(reports))
    return IslandsJob(mesh, uv, report)


@dataclass(frozen=True)
class _Island:
    """One island's disk map: `uv` (k, 2) of the input's `vertices` (k,), and its report."""

    uv: FloatArray
    vertices: IndexArray
    report: dict[str, Any]


def _island(mesh: TriMesh, k: int, faces: IndexArray, keep_face: np.ndarray, method: str, *,
            fill_holes: bool | str, puncture_closed: bool, up: str, puncture_rings: int,
            log: Callable[[str], None] | None, **options: Any) -> _Island:
    """Map island `k` (the input's `faces`) as `islands_job` says; clear `keep_face` of the
    faces a puncture removed."""
    island, vertices = submesh(mesh, faces)
    punctured = None
    work = island
    v_of = np.arange(island.n_vertices)       # island vertex of each work vertex, or -1
    f_of = np.arange(island.n_faces)          # island face of each work face, or -1
    try:
        if fill_holes == "all" and len(boundary_loops(island)) > 1:
            filled = fill_holes_of(island, keep_outer=False)
            work = filled.mesh
            v_of = np.concatenate([v_of, np.full(filled.added_vertices.size, -1)])
            f_of = np.concatenate([f_of, np.full(filled.added_faces.size, -1)])
        if puncture_closed and not work.boundary_mask.any():
            pole = default_puncture_vertex(work, up=up)
            punctured = int(vertices[v_of[pole]]) if v_of[pole] >= 0 else None
            r = puncture(work, vertex=pole, rings=puncture_rings)
            work, v_of, f_of = r.mesh, v_of[r.kept_vertices], f_of[r.kept_faces]
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            job = _small_or_mapped(work, method, fill_holes=fill_holes is True, log=log,
                                   **options)
        for w in caught:   # each island's warnings, said once and named
            warnings.warn(f"island {k}: {w.message}", w.category, stacklevel=3)
    except BemapError as exc:
        exc.args = (f"island {k} ({island.n_faces} faces): {exc.args[0]}", *exc.args[1:])
        raise
    keep_face[faces] = False
    keep_face[faces[f_of[f_of >= 0]]] = True
    own = v_of >= 0
    island = work
    rep = {key: job.report[key] for key in
           ("method", "beta", *ISLAND_MEASURES, "folds", "seconds", "filled_loops")}
    if (f_of < 0).any():    # patches of --fill-holes all: measured on what is written
        written = keep_faces(island, f_of >= 0)
        s = distortion_summary(written.mesh, np.asarray(job.uv)[written.kept_vertices])
        rep.update({key: s[key] for key in (*ISLAND_MEASURES, "folds")})
        island = written.mesh
    rep.update(island=k, n_vertices=island.n_vertices, n_faces=island.n_faces,
               surface_area=float(island.double_areas.sum() / 2), punctured=punctured)
    if log is not None:
        log(f"island {k}: {island.n_faces} faces, angle mean {rep['angle_mean']:.3f}")
    return _Island(job.uv[own], vertices[v_of[own]], rep)
