"""``bemap register`` and the batch's ``register`` task: fill holes, register, trim, report."""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from bemap.applications.register import Landmarks, Registration, read_landmarks, register_landmarks
from bemap.jobs.holes import fill_report, prepare_holes
from bemap.mesh.core import TriMesh
from bemap.parameterization import DiskMap

__all__ = ["RegisterJob", "register_job"]


@dataclass(frozen=True)
class RegisterJob:
    """A source surface placed on a target, as it is written, and its report.

    Attributes
    ----------
    mesh : TriMesh
        The source's own vertices (moved onto the target) and faces.
    registration : Registration
        As computed (on the filled surfaces when holes were filled).
    landmarks : Landmarks
        As read, on the surfaces registered.
    report : dict
        The registration's ``info`` (its per-step ``disk_residual`` left out) and the
        source's hole-filling keys (`bemap.jobs.fill_report`).
    """

    mesh: TriMesh
    registration: Registration
    landmarks: Landmarks
    report: dict[str, Any]


def register_job(source: TriMesh, target: TriMesh, landmarks: str | os.PathLike[str], *,
                 source_name: str, target_name: str, fill_holes: bool = False,
                 g: DiskMap | None = None, backend: str = "auto",
                 log: Callable[[str], None] | None = None) -> RegisterJob:
    """Register a user's mesh onto another the way ``bemap register`` does.

    Parameters
    ----------
    source, target : TriMesh
        As read.
    landmarks : str or path
        The landmark file (``docs/formats.md``), read against the surfaces registered.
    source_name, target_name : str
        The keys of the two surfaces' sets in the file (their file stems).
    fill_holes : bool, optional
        Fill every boundary loop but the longest of both surfaces first; the output
        keeps the source's own vertices and faces.
    g : DiskMap, optional
        The target's balanced map, computed once for many sources: `target` is then
        ``g.mesh``, already filled when `fill_holes` (the batch's template).
    backend : str, optional
    log : callable, optional

    Returns
    -------
    RegisterJob

    Raises
    ------
    BemapError
        From the filling, the landmark file and the registration.
    """
    src, filled = prepare_holes(source, fill=fill_holes, log=log)
    if g is not None:
        tgt = g.mesh
    else:
        tgt, _ = prepare_holes(target, fill=fill_holes, log=log)
    lm = read_landmarks(landmarks, src, tgt, source_name=source_name, target_name=target_name)
    if log is not None:
        log(f"{lm.interior_source.size} interior and {lm.boundary_source.size} boundary "
            "landmarks")
    reg = register_landmarks(src, tgt, lm, g=g, backend=backend)
    moved = reg.mesh
    if filled is not None:   # the source's own vertices and faces, placed on the target
        moved = TriMesh(filled.trim(reg.mesh.vertices), filled.original_mesh.faces)
    report = {k: v for k, v in reg.info.items() if k != "disk_residual"}
    report.update(fill_report(filled))
    return RegisterJob(moved, reg, lm, report)
