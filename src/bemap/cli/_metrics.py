"""``bemap metrics MESH --uv UV``: score any disk map, also one made by another tool."""

from __future__ import annotations

import argparse

from bemap.cli._common import emit_json
from bemap.io import read_mesh, read_uv
from bemap.mesh.checks import require_disk
from bemap.metrics.distortion import distortion_summary

HELP = "angle / area distortion, folds and quality of a map (.npy, .csv, .obj vt, .ply u,v)"


OPTIONS = ("json",)
PLOT = ""


def add_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("mesh", help="the surface mesh")
    p.add_argument("--uv", required=True,
                   help="the map: .npy / .csv (n, 2), or an .obj with vt or a .ply with u, v")


def run(args: argparse.Namespace) -> int:
    mesh = read_mesh(args.mesh)
    uv = read_uv(args.uv, n_vertices=mesh.n_vertices)
    boundary = require_disk(mesh)
    s = distortion_summary(mesh, uv, boundary=boundary)
    s.update(n_vertices=mesh.n_vertices, n_faces=mesh.n_faces, mesh=args.mesh, uv=args.uv)
    if args.json:
        emit_json(s)
    else:
        for k, v in s.items():
            print(f"{k:>22}: {v}")
    return 0
