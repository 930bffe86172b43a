"""``bemap remesh IN -o OUT``: a uniform disk lattice pulled back to the surface (Section 5.1)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from bemap.applications.remesh import remesh, remesh_quality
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
from bemap.parameterization import METHODS, DiskMap

HELP = "remesh a disk-like surface with near-equilateral triangles through its disk map"


OPTIONS = ("method", "solver", "json", "ply", "plot", "fill", "repair")
PLOT = ("histograms of the triangles' angles, areas and quality for the raw mesh and the "
        "remeshes of the conformal, balanced and equiareal maps (implies --compare)")


def add_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("input", help="mesh file (.obj, .ply, .off, .stl)")
    p.add_argument("-o", "--output", required=True,
                   help="the remeshed surface (.obj, .ply, .off, .stl)")
    p.add_argument("--vertices", type=int_arg("vertices"), default=None, metavar="N",
                   help="lattice vertices over the whole disk (default: the input's count)")
    p.add_argument("--compare", action="store_true",
                   help="also remesh with the other two maps and report all three")


def _label(result: DiskMap) -> str:
    return result.method if result.beta is None else f"{result.method} (beta {result.beta:.3f})"


def run(args: argparse.Namespace) -> int:
    log = Progress(args)
    check_output_suffix(args.output, MESH_SUFFIXES, inputs=(args.input,))
    if args.plot:
        check_output_suffix(args.plot, (".png",), inputs=(args.input, args.output))
    if args.vertices is not None and args.vertices < 7:
        raise UsageError(f"--vertices must be at least 7, got {args.vertices}")
    mesh, repairs, _, _ = apply_repairs(read_mesh(args.input), args, log)
    log(f"read {args.input}: {mesh.n_vertices} vertices, {mesh.n_faces} faces")
    main_map = METHODS[args.method](mesh, **method_call_options(args, log))
    log(describe_map(main_map))
    main_remesh = remesh(main_map, n_vertices=args.vertices)
    # the same keys every run: "compare" is empty without --compare / --plot
    report: dict[str, Any] = {"input": args.input, "output": args.output,
                              "method": main_map.method, "beta": main_map.beta,
                              "raw": remesh_quality(mesh),
                              "remesh": remesh_quality(main_remesh.mesh), "compare": {}}
    meshes = {"raw": mesh, _label(main_map): main_remesh.mesh}
    if args.compare or args.plot:
        for name in ("conformal", "balanced", "equiareal"):
            if name == args.method:
                continue
            other_map = METHODS[name](mesh, backend=args.backend, paper=args.paper)
            other = remesh(other_map, n_vertices=args.vertices)
            report["compare"][name] = {"beta": other_map.beta, **remesh_quality(other.mesh)}
            meshes[_label(other_map)] = other.mesh
            log(f"remeshed with the {name} map")
    if args.plot:
        from bemap.viz import plot_remesh_histograms

        plot_remesh_histograms(args.plot, meshes, title=f"remeshing {Path(args.input).name}")
        log(f"wrote {args.plot}")
    # last: a failed picture leaves no output
    write_mesh(args.output, main_remesh.mesh, double=args.double)
    log(f"wrote {args.output}: {main_remesh.mesh.n_vertices} vertices")
    report.update(repairs)
    if args.json:
        emit_json(report)
    elif not args.quiet:
        rows = {"raw": report["raw"], _label(main_map): report["remesh"]}
        rows.update({f"{k} (beta {v['beta']:.3f})": v for k, v in report["compare"].items()})
        for k, v in rows.items():
            print(f"{k:>24}: quality Q/l mean {v['quality_rel_mean']:.4f}, angle SD "
                  f"{v['angle_sd']:.2f} deg, area CV {v['area_cv']:.3f}, "
                  f"{v['n_vertices']} vertices")
    return 0
