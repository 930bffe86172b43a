"""``bemap param IN -o OUT``: a disk map of a mesh."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from bemap.cli._common import (
    MAP_GROUP,
    OUTPUTS_GROUP,
    Progress,
    UsageError,
    apply_repairs,
    check_distinct_outputs,
    check_output_suffix,
    describe_map,
    emit_json,
    float_arg,
    method_call_options,
    option_group,
    plural,
)
from bemap.errors import require_extra
from bemap.io import read_mesh, write_map
from bemap.jobs import param_job
from bemap.mesh.core import TriMesh
from bemap.metrics.distortion import distortion_summary
from bemap.parameterization import parameterize_disk

OUTPUTS = (".obj", ".ply", ".glb", ".npy", ".csv")


#: the shared option families this command takes (``_common.OPTION_FAMILIES``)
OPTIONS = ("method", "solver", "json", "plot", "ply", "fill", "parts", "repair")
PLOT = "the conformal, balanced and equiareal maps with their angle and area distortion"


def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("input", help="mesh file (.obj, .ply, .off, .stl, .glb, .gltf)")
    p = option_group(parser, OUTPUTS_GROUP)
    p.add_argument("-o", "--output", required=True,
                   help="output; the suffix picks the format: .obj (vt UVs), .ply (s, t UVs), "
                        ".glb (TEXCOORD_0), .npy or .csv (the (n, 2) map)")
    p.add_argument("--uv-space", choices=("texture", "disk"), default=None,
                   help="UVs in texture space [0, 1]^2, (x + 1) / 2 (default for .obj and "
                        ".ply), or the unit disk itself (default for .npy and .csv)")
    p.add_argument("--texture", metavar="PNG",
                   help="also render the surface with a checkerboard through the map, the disk "
                        "beside it (needs bemap[morph])")
    p.add_argument("--flat", action="store_true",
                   help="write the flattened disk itself as the mesh (z = 0)")
    p = option_group(parser, MAP_GROUP)
    p.add_argument("--islands", action="store_true",
                   help="map every connected piece to its own disk and pack the disks into "
                        "[0, 1]^2, scaled by surface area (even texel density); the JSON "
                        "report lists each island")
    p.add_argument("--margin", type=float_arg("island_margin"), default=0.01,
                   help="with --islands: the gap between islands, a fraction of the "
                        "texture's side (default 0.01)")


def run(args: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    log = Progress(args)
    check_output_suffix(args.output, OUTPUTS, inputs=(args.input,))
    check_distinct_outputs({"-o": args.output, "--plot": args.plot, "--texture": args.texture})
    if args.double and not args.output.lower().endswith(".ply"):
        raise UsageError(f"--double writes a PLY in float64; {Path(args.output).suffix or 'this'} "
                         "output has no float32 / float64 choice: drop --double")
    for picture in (args.plot, args.texture):
        if picture:
            check_output_suffix(picture, (".png",), inputs=(args.input, args.output))
    if args.texture:
        require_extra("pyvista", "morph", "--texture (the checkerboard render)")
    island_puncture = (False, 1)
    if args.islands:
        _check_islands_options(args)
        if args.puncture_rings != 1 and args.puncture is None:
            raise UsageError("--puncture-rings needs --puncture")
        # each closed island is punctured at its own pole, after the repairs
        island_puncture = (args.puncture is not None, args.puncture_rings)
        args.puncture, args.puncture_rings = None, 1
        island_fill, args.fill_holes = args.fill_holes, False
    elif args.margin != 0.01:
        raise UsageError("--margin is the gap between packed islands: it needs --islands")
    mesh = read_mesh(args.input)
    log(f"read {args.input}: {mesh.n_vertices} vertices, {mesh.n_faces} faces")
    mesh, repairs, _, done = apply_repairs(mesh, args, log, fill=False)
    if args.islands:
        return _run_islands(args, mesh, repairs, log, t0, puncture=island_puncture,
                            fill=island_fill)
    job = param_job(mesh, args.method, fill_holes=args.fill_holes, outer_vertex=args.outer_vertex,
                    keep_filled=args.keep_filled, log=log, warn_cuts="seam" not in repairs,
                    **method_call_options(args, log))
    result, out_mesh, out_uv = job.result, job.mesh, job.uv
    report = dict(job.report)
    if out_mesh is done.mesh and not (done.input_face >= 0).all():
        # --fill-holes all: the patches are not the input's; the measures are on what is
        out_mesh, out_uv = done.on_input(out_uv)
        report.update({k: v for k, v in distortion_summary(out_mesh, out_uv).items()
                       if k in report})
        report["n_vertices"], report["n_faces"] = out_mesh.n_vertices, out_mesh.n_faces
    mesh = result.mesh   # what was mapped: the filled mesh with --fill-holes
    log(f"{describe_map(result)}, {result.seconds['total']:.2f} s")
    conv = result.info.get("convergence")
    if conv is not None:
        log(f"{'stopped normally' if conv['normal'] else 'stopped early'}: "
            f"{conv['why']}")
    extra: dict[str, float] = {}
    if args.plot:  # first: a plot that fails leaves no output behind
        from bemap.viz import plot_disk_maps

        t_plot = time.perf_counter()

        common = {"backend": args.backend, "paper": args.paper}
        trio = ("conformal", "balanced", "equiareal")
        maps = [result if name == result.method else parameterize_disk(mesh, name, **common)
                for name in trio]
        if result.method not in trio:
            maps.insert(1, result)
        plot_disk_maps(args.plot, maps, title=f"{Path(args.input).name}: {mesh.n_faces} faces")
        extra["plot_seconds"] = time.perf_counter() - t_plot
        log(f"wrote {args.plot}")
    if args.texture:  # first too
        from bemap.viz import plot_checkerboard

        t_tex = time.perf_counter()

        label = result.method if result.beta is None else \
            f"{result.method}, beta = {result.beta:.3f}"
        plot_checkerboard(args.texture, out_mesh.vertices, out_mesh.faces, [(label, out_uv)])
        extra["texture_seconds"] = time.perf_counter() - t_tex
        log(f"wrote {args.texture}")
    write_map(args.output, out_mesh, out_uv, flat=args.flat, uv_space=args.uv_space,
              double=args.double)
    log(f"wrote {args.output}")
    out = report
    out.update(repairs)
    out["input"] = args.input
    out["output"] = args.output
    out["plot_seconds"] = extra.get("plot_seconds")
    out["texture_seconds"] = extra.get("texture_seconds")
    out["wall_seconds"] = time.perf_counter() - t0
    if args.json:
        emit_json(out)
    elif not args.quiet:
        also = ""
        if "plot_seconds" in extra:  # the picture maps the mesh twice more: say so, and its cost
            also += (f"; --plot mapped it with the other two methods too and drew them: "
                     f"{extra['plot_seconds']:.2f} s")
        if "texture_seconds" in extra:
            also += f"; --texture rendered in {extra['texture_seconds']:.2f} s"
        print(f"{describe_map(result)} of {args.input}: angle distortion mean "
              f"{out['angle_mean']:.3f} / SD {out['angle_sd']:.3f} deg, area ratio mean "
              f"{out['area_mean']:.4f} / SD {out['area_sd']:.4f}, "
              f"{plural(out['folds'], 'fold')}, {out['seconds']:.2f} s -> {args.output}{also}; "
              f"{out['wall_seconds']:.2f} s in all")
    return 0


def _check_islands_options(args: argparse.Namespace) -> None:
    for flag, on in (("--plot", args.plot), ("--flat", args.flat),
                     ("--keep-filled", args.keep_filled),
                     ("--outer-vertex", args.outer_vertex is not None),
                     ("--uv-space disk", args.uv_space == "disk"),
                     ("--puncture V", args.puncture not in (None, -1)),
                     ("--seam", args.seam is not None)):
        if on:
            raise UsageError(f"--islands packs every island into [0, 1]^2 (texture space): "
                             f"{flag} is for one disk map; drop {flag.split()[0]}")


def _run_islands(args: argparse.Namespace, mesh: TriMesh, repairs: dict[str, Any],
                 log: Progress, t0: float, *, puncture: tuple[bool, int],
                 fill: bool | str) -> int:
    from bemap.io import from_texture_space
    from bemap.jobs import islands_job

    job = islands_job(mesh, args.method, margin=args.margin, fill_holes=fill,
                      puncture_closed=puncture[0], up=args.up, puncture_rings=puncture[1],
                      log=log,
                      **method_call_options(args, log))
    if args.texture:
        from bemap.viz import plot_checkerboard

        plot_checkerboard(args.texture, job.mesh.vertices, job.mesh.faces,
                          [(f"{args.method}, {job.report['n_islands']} islands",
                            from_texture_space(job.uv))], flat="the atlas")
        log(f"wrote {args.texture}")
    write_map(args.output, job.mesh, from_texture_space(job.uv), uv_space="texture",
              double=args.double)
    log(f"wrote {args.output}")
    out = dict(job.report)
    out.update(repairs)
    out.update(input=args.input, output=args.output,
               wall_seconds=time.perf_counter() - t0)
    if args.json:
        emit_json(out)
    elif not args.quiet:
        article = "an" if args.method[0] in "aeiou" else "a"
        print(f"{plural(out['n_islands'], 'island')} of {args.input}, each {article} "
              f"{args.method} "
              f"disk map, packed into [0, 1]^2 ({100 * out['packing']['coverage']:.0f} % "
              f"covered): angle distortion mean {out['angle_mean']:.3f} deg, area ratio SD "
              f"{out['area_sd']:.4f} (area-weighted over islands), "
              f"{plural(out['folds'], 'fold')} -> {args.output}; "
              f"{out['wall_seconds']:.2f} s in all")
    return 0
