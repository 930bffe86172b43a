"""``bemap remesh IN -o OUT``: a uniform disk lattice pulled back to the surface (Section 5.1)."""

from __future__ import annotations

import argparse
from typing import Any

from bemap.applications.remesh import remesh, remesh_quality
from bemap.cli._common import (
    Progress,
    UsageError,
    add_repair_args,
    apply_repairs,
    beta_arg,
    check_beta_option,
    check_output_suffix,
    emit_json,
    int_arg,
)
from bemap.io import MESH_SUFFIXES, read_mesh, write_mesh
from bemap.parameterization import METHODS
from bemap.solvers.sparse import BACKENDS

HELP = "remesh a disk-like surface with near-equilateral triangles through its disk map"


def add_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("input", help="mesh file (.obj, .ply, .off, .stl)")
    p.add_argument("-o", "--output", required=True,
                   help="the remeshed surface (.obj, .ply, .off, .stl)")
    p.add_argument("--vertices", type=int_arg("vertices"), default=None, metavar="N",
                   help="lattice vertices over the whole disk (default: the input's count)")
    p.add_argument("-m", "--method", default="balanced", choices=sorted(METHODS))
    p.add_argument("--beta", type=beta_arg, default="auto")
    p.add_argument("--compare", action="store_true",
                   help="also remesh with beta = 0 and beta = 1 and report all three")
    p.add_argument("--report", metavar="PNG",
                   help="histograms of angles, areas and quality (implies --compare)")
    p.add_argument("--json", action="store_true", help="print one JSON report on stdout")
    p.add_argument("--solver", "--backend", dest="backend", default="auto",
                   choices=("auto", *BACKENDS))
    add_repair_args(p)


def run(args: argparse.Namespace) -> int:
    log = Progress(args)
    check_output_suffix(args.output, MESH_SUFFIXES, inputs=(args.input,))
    check_beta_option(args)
    if args.report:
        check_output_suffix(args.report, (".png",), inputs=(args.input, args.output))
    if args.vertices is not None and args.vertices < 7:
        raise UsageError(f"--vertices must be at least 7, got {args.vertices}")
    mesh, repairs, _ = apply_repairs(read_mesh(args.input), args, log)
    log(f"read {args.input}: {mesh.n_vertices} vertices, {mesh.n_faces} faces")
    opts: dict[str, Any] = {"backend": args.backend}
    if args.method == "balanced":
        opts["beta"] = args.beta
    main_map = METHODS[args.method](mesh, **opts)
    log(f"{main_map.method} map, beta = {main_map.beta:.4f}")
    main_remesh = remesh(main_map, n_vertices=args.vertices)
    label = f"{main_map.method} (beta {main_map.beta:.3f})"
    report: dict[str, Any] = {"input": args.input, "output": args.output,
                              "raw": remesh_quality(mesh), label: remesh_quality(main_remesh.mesh)}
    meshes = {"raw": mesh, label: main_remesh.mesh}
    if args.compare or args.report:
        for name in ("conformal", "equiareal"):
            if name == args.method:
                continue
            other = remesh(METHODS[name](mesh, backend=args.backend), n_vertices=args.vertices)
            key = f"{name} (beta {other.beta:.0f})"
            report[key] = remesh_quality(other.mesh)
            meshes[key] = other.mesh
            log(f"remeshed with the {name} map")
    if args.report:
        from bemap.viz import plot_remesh_histograms

        plot_remesh_histograms(args.report, meshes, title=f"remeshing {args.input}")
        log(f"wrote {args.report}")
    write_mesh(args.output, main_remesh.mesh)  # last: a failed picture leaves no output
    log(f"wrote {args.output}: {main_remesh.mesh.n_vertices} vertices")
    report.update(repairs)
    if args.json:
        emit_json(report)
    elif not args.quiet:
        for k, v in report.items():
            if isinstance(v, dict):
                print(f"{k:>24}: Q/l {v['quality_rel_mean']:.4f}, angle SD {v['angle_sd']:.2f}"
                      f" deg, area CV {v['area_cv']:.3f}, {v['n_vertices']} vertices")
    return 0
