"""``bemap param IN -o OUT``: a disk map of a mesh."""

from __future__ import annotations

import argparse
import time
from typing import Any

from bemap.cli._common import (
    Progress,
    add_repair_args,
    apply_repairs,
    beta_arg,
    check_beta_option,
    check_output_suffix,
    emit_json,
)
from bemap.io import read_mesh, write_map
from bemap.mesh.core import TriMesh
from bemap.metrics.distortion import distortion_summary
from bemap.parameterization import METHODS, DiskMap, GEvaluation
from bemap.solvers.sparse import BACKENDS

HELP = "disk map (balanced, conformal or equiareal) of a simply connected open mesh"
OUTPUTS = (".obj", ".ply", ".npy", ".csv")


def add_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("input", help="mesh file (.obj, .ply, .off, .stl)")
    p.add_argument("-o", "--output", required=True,
                   help="output; the suffix picks the format: .obj (vt UVs), .ply (u, v), "
                        ".npy or .csv (the (n, 2) map)")
    p.add_argument("-m", "--method", default="balanced", choices=sorted(METHODS))
    p.add_argument("--beta", type=beta_arg, default="auto",
                   help="balancing coefficient in [0, 1] or 'auto' (beta*, default)")
    p.add_argument("--paper", action="store_true",
                   help="the published algorithm exactly (no fold repair)")
    p.add_argument("--flat", action="store_true",
                   help="write the flattened disk itself as the mesh (z = 0)")
    p.add_argument("--json", action="store_true", help="print one JSON report on stdout")
    p.add_argument("--plot", metavar="PNG",
                   help="PNG of conformal, balanced and equiareal maps with their distortion")
    p.add_argument("--solver", "--backend", dest="backend", default="auto",
                   choices=("auto", *BACKENDS), help="sparse Cholesky backend")
    add_repair_args(p)


def report(result: DiskMap, summary: dict[str, Any]) -> dict[str, Any]:
    """The JSON report of one map (keys documented in the README)."""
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
    out["conformal_refinement"] = info.get("conformal_refinement")
    out["solver_recovered"] = info.get("solver_recovered", [])
    out["note"] = info.get("note")
    return out


def run(args: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    log = Progress(args)
    check_output_suffix(args.output, OUTPUTS, inputs=(args.input,))
    check_beta_option(args)
    if args.plot:
        check_output_suffix(args.plot, (".png",), inputs=(args.input, args.output))
    mesh = read_mesh(args.input)
    log(f"read {args.input}: {mesh.n_vertices} vertices, {mesh.n_faces} faces")
    mesh, repairs, filled = apply_repairs(mesh, args, log)
    common = {"paper": args.paper, "backend": args.backend}
    if args.method == "balanced":
        def progress(ev: GEvaluation) -> None:
            log(f"g(beta = {ev.beta:.4f}) = {ev.energy:.6g} after {ev.iterations} iterations")

        result = METHODS["balanced"](mesh, beta=args.beta, callback=progress, **common)
    else:
        result = METHODS[args.method](mesh, **common)
    log(f"{result.method} map: beta = {result.beta:.4f}, E = {result.energy:.6g}, "
        f"{result.seconds['total']:.2f} s")
    out_mesh, out_uv = mesh, result.uv
    if filled is not None and not args.keep_filled:  # the input's own vertices and faces
        n0, m0 = filled.n_original_vertices, filled.n_original_faces
        out_mesh = TriMesh(mesh.vertices[:n0], mesh.faces[:m0])
        out_uv = result.uv[:n0]
    summary = distortion_summary(out_mesh, out_uv, boundary=result.boundary)
    if args.plot:  # first: a plot that fails leaves no output behind
        from bemap.viz import plot_disk_maps

        others = {name: METHODS[name](mesh, **common) for name in ("conformal", "equiareal")}
        maps = [others["conformal"], result, others["equiareal"]] if result.method == "balanced" \
            else [others.get("conformal", result), result]
        plot_disk_maps(args.plot, maps, title=f"{args.input}: {mesh.n_faces} faces")
        log(f"wrote {args.plot}")
    write_map(args.output, out_mesh, out_uv, flat=args.flat)
    log(f"wrote {args.output}")
    out = report(result, summary)
    out["n_vertices"], out["n_faces"] = out_mesh.n_vertices, out_mesh.n_faces
    out.update(repairs)
    out["input"] = args.input
    out["output"] = args.output
    out["wall_seconds"] = time.perf_counter() - t0
    if args.json:
        emit_json(out)
    elif not args.quiet:
        print(f"{result.method} map of {args.input}: beta = {result.beta:.4f}, "
              f"E_beta = {result.energy:.6g}, angle {out['angle_mean']:.3f}/{out['angle_sd']:.3f}"
              f" deg, area ratio {out['area_mean']:.4f}/{out['area_sd']:.4f}, "
              f"{out['folds']} folds, {out['seconds']:.2f} s -> {args.output}")
    return 0
