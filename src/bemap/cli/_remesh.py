"""``bemap remesh IN -o OUT``: a uniform disk lattice pulled back to the surface (Section 5.1)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from bemap.cli._common import (
    Progress,
    UsageError,
    apply_repairs,
    check_output_suffix,
    describe_map,
    emit_json,
    int_arg,
    method_call_options,
)
from bemap.io import MESH_SUFFIXES, read_mesh, write_mesh
from bemap.jobs.remesh import map_label, remesh_job

OPTIONS = ("method", "solver", "json", "ply", "plot", "fill", "repair")
PLOT = ("histograms of the triangles' angles, areas and quality for the raw mesh and the "
        "remeshes of the conformal, balanced and equiareal maps (implies --compare)")


def add_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("input", help="mesh file (.obj, .ply, .off, .stl, .glb, .gltf)")
    p.add_argument("-o", "--output", required=True,
                   help="the remeshed surface (.obj, .ply, .off, .stl)")
    p.add_argument("--vertices", type=int_arg("vertices"), default=None, metavar="N",
                   help="lattice vertices over the whole disk (default: the input's count)")
    p.add_argument("--rim", choices=("lattice", "circle"), default="lattice",
                   help="the remesh's outline: lattice, the paper's lattice triangles inside "
                        "the map (default; a staircase inside the boundary); circle, a ring "
                        "of vertices on the surface's boundary joined to the lattice")
    p.add_argument("--compare", action="store_true",
                   help="also remesh with the other two maps and report all three")


def run(args: argparse.Namespace) -> int:
    log = Progress(args)
    check_output_suffix(args.output, MESH_SUFFIXES, inputs=(args.input,))
    if args.plot:
        check_output_suffix(args.plot, (".png",), inputs=(args.input, args.output))
    if args.vertices is not None and args.vertices < 7:
        raise UsageError(f"--vertices must be at least 7, got {args.vertices}")
    if args.keep_filled:
        raise UsageError("--keep-filled writes the patches of a map; the remesh covers the "
                         "filled holes anyway: drop --keep-filled")
    mesh = read_mesh(args.input)
    mesh, repairs, _, _ = apply_repairs(mesh, args, log, fill=False)
    log(f"read {args.input}: {mesh.n_vertices} vertices, {mesh.n_faces} faces")
    job = remesh_job(mesh, args.method, vertices=args.vertices, rim=args.rim,
                     compare=bool(args.compare or args.plot), fill_holes=args.fill_holes,
                     outer_vertex=args.outer_vertex,
                     log=log, **method_call_options(args, log))
    log(describe_map(job.result))
    if args.plot:
        from bemap.viz import plot_remesh_histograms

        plot_remesh_histograms(args.plot, job.meshes, title=f"remeshing {Path(args.input).name}")
        log(f"wrote {args.plot}")
    # last: a failed picture leaves no output
    write_mesh(args.output, job.mesh, double=args.double)
    log(f"wrote {args.output}: {job.mesh.n_vertices} vertices")
    report: dict[str, Any] = {"input": args.input, "output": args.output, **job.report}
    report.update(repairs)
    if args.json:
        emit_json(report)
    elif not args.quiet:
        rows = {"raw": report["raw"], map_label(job.result): report["remesh"]}
        rows.update({f"{k} (beta {v['beta']:.3f})": v for k, v in report["compare"].items()})
        for k, v in rows.items():
            print(f"{k:>24}: quality Q/l mean {v['quality_rel_mean']:.4f}, angle SD "
                  f"{v['angle_sd']:.2f} deg, area CV {v['area_cv']:.3f}, "
                  f"{v['n_vertices']} vertices")
    return 0
