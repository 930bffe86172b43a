"""``bemap metrics MESH --uv UV``: score any disk map, also one made by another tool."""

from __future__ import annotations

import argparse

from bemap.cli._common import emit_json, plural
from bemap.io import read_mesh, read_uv
from bemap.mesh.checks import require_disk
from bemap.metrics.distortion import distortion_summary

HELP = "angle / area distortion, folds and quality of a map (.npy, .csv, .obj vt, .ply u,v)"


OPTIONS = ("json",)


def add_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("mesh", help="the surface mesh")
    p.add_argument("--uv", required=True,
                   help="the map: .npy / .csv (n, 2), an .obj with vt, or a .ply with s, t "
                        "(or u, v / texture_u, texture_v)")
    p.add_argument("--uv-space", choices=("auto", "texture", "disk"), default="auto",
                   help="where the file's UVs live: texture [0, 1]^2 or the unit disk (default: "
                        "what a bemap file records, else texture when all lie in [0, 1])")


def run(args: argparse.Namespace) -> int:
    mesh = read_mesh(args.mesh)
    uv = read_uv(args.uv, n_vertices=mesh.n_vertices, uv_space=args.uv_space)
    boundary = require_disk(mesh)
    s = distortion_summary(mesh, uv, boundary=boundary)
    s.update(n_vertices=mesh.n_vertices, n_faces=mesh.n_faces, mesh=args.mesh, uv=args.uv)
    if args.json:
        emit_json(s)
    else:
        print(f"angle distortion: mean {s['angle_mean']:.4f} / SD {s['angle_sd']:.4f} deg; "
              f"area ratio: mean {s['area_mean']:.4f} / SD {s['area_sd']:.4f} "
              f"(mean |log| {s['log_area_mean']:.4f}); {plural(s['folds'], 'fold')}; "
              f"triangle quality Q/l: map {s['quality_rel_mean']:.4f}, "
              f"mesh {s['mesh_quality_rel_mean']:.4f}")
    return 0
