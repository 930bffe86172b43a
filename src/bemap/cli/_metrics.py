"""``bemap metrics MESH [--uv MAP]``: score any map, bemap's or another tool's, seams and all."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from bemap.cli._common import UsageError, emit_json, plural, repairs_from_args
from bemap.errors import BemapError, MeshIOError
from bemap.io import (
    FORMATS,
    UV_SUFFIXES,
    from_texture_space,
    per_vertex_uv,
    read_mesh,
    read_mesh_uv,
    read_uv,
    uv_space_of,
)
from bemap.jobs.repairs import repair_mesh
from bemap.mesh.checks import is_disk, require_disk
from bemap.mesh.core import TriMesh
from bemap.mesh.weld import weld
from bemap.metrics.distortion import distortion_summary
from bemap.metrics.islands import match_corner_uv, score_corner_map

OPTIONS = ("json", "parts")


def add_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("mesh", help="the surface mesh (its own UVs are scored when --uv is not "
                                "given)")
    p.add_argument("--uv", default=None,
                   help="the map: .npy / .csv (n, 2), or a mesh file with UVs (.obj vt, "
                        ".glb / .gltf TEXCOORD_0, .ply s, t): its faces are matched to the "
                        "mesh's by position, so a welded, repaired or seamed map scores "
                        "against the file it came from")
    p.add_argument("--uv-space", choices=("auto", "texture", "disk"), default="auto",
                   help="where the map's UVs live: texture [0, 1]^2 or the unit disk "
                        "(default: what a bemap file records, else texture when all lie in "
                        "[0, 1]); only the boundary's radii depend on it")


def _score(mesh: TriMesh, C: np.ndarray, where: str) -> dict[str, Any]:
    """One disk map: the classic report (with the boundary's radii); else island by island."""
    try:
        U = per_vertex_uv(C, mesh.faces, mesh.n_vertices, Path(where))
    except MeshIOError:     # a seam (or a vertex in no face): scored island by island
        U = None
    if U is not None and is_disk(mesh):
        s = distortion_summary(mesh, U, boundary=require_disk(mesh))
        s.update(n_islands=1, islands=None)
        return s
    return score_corner_map(mesh, C)


def run(args: argparse.Namespace) -> int:
    # the file's own UVs come from the same read as its surface
    raw, C = read_mesh_uv(args.mesh) if args.uv is None else (read_mesh(args.mesh), None)
    mesh = raw
    try:
        mesh = repair_mesh(mesh, repairs_from_args(args, mesh)).mesh
    except ValueError as exc:
        if isinstance(exc, BemapError):
            raise
        raise UsageError(str(exc)) from None
    covered = mesh.n_faces
    if C is not None:
        if uv_space_of(args.mesh, C, args.uv_space) == "texture":
            C = from_texture_space(C)
        if C.shape[0] != mesh.n_faces:   # repairs changed the faces: match them back
            C, faces = match_corner_uv(mesh, raw.vertices, raw.faces, C)
            mesh, covered = TriMesh(mesh.vertices, mesh.faces[faces]), faces.size
    elif Path(args.uv).suffix.lower() in UV_SUFFIXES:
        U = read_uv(args.uv, uv_space=args.uv_space)
        if len(U) != mesh.n_vertices:
            hint = ""
            if getattr(args, "weld", None) is None and weld(mesh).mesh.n_vertices == len(U):
                hint = ": it was made on the welded mesh, so pass --weld too"
            raise MeshIOError(f"expected {mesh.n_vertices} map rows in {Path(args.uv).name} "
                              f"(one per vertex), found {len(U)}{hint or ''}; a map file "
                              "with the mesh in it (.obj, .ply, .glb) is matched face by face")
        C = U[mesh.faces]
    elif Path(args.uv).suffix.lower() in FORMATS:
        other, other_uv = read_mesh_uv(args.uv)
        C, faces = match_corner_uv(mesh, other.vertices, other.faces, other_uv)
        if uv_space_of(args.uv, C, args.uv_space) == "texture":
            C = from_texture_space(C)    # the disk map's own coordinates (its boundary radius)
        if faces.size < mesh.n_faces:
            mesh = TriMesh(mesh.vertices, mesh.faces[faces])
        covered = faces.size
    else:
        raise MeshIOError(f"cannot read a map from {Path(args.uv).name}: use .npy, .csv, or a "
                          f"mesh file with UVs ({', '.join(FORMATS)})")
    s = _score(mesh, C, args.uv or args.mesh)
    s.update(n_vertices=mesh.n_vertices, n_faces=mesh.n_faces, faces_mapped=covered,
             mesh=args.mesh, uv=args.uv or args.mesh)
    if args.json:
        emit_json(s)
        return 0
    where = "" if s["n_islands"] == 1 else \
        f" (area-weighted over {plural(s['n_islands'], 'island')})"
    line = (f"angle distortion: mean {s['angle_mean']:.4f} / SD {s['angle_sd']:.4f} deg; "
            f"area ratio: mean {s['area_mean']:.4f} / SD {s['area_sd']:.4f} "
            f"(mean |log| {s['log_area_mean']:.4f}){where}; {plural(s['folds'], 'fold')}")
    if s["islands"] is None:
        line += (f"; triangle quality Q/l: map {s['quality_rel_mean']:.4f}, "
                 f"mesh {s['mesh_quality_rel_mean']:.4f}")
    elif s["n_islands"] > 1:
        line += f"; texel density SD {s['texel_density_sd']:.3f} across islands"
    print(line)
    return 0
