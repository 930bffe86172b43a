"""``bemap register SOURCE TARGET --landmarks LM.json -o OUT``: landmark registration (5.2)."""

from __future__ import annotations

import argparse
from pathlib import Path

from bemap.cli._common import Progress, check_output_suffix, emit_json, plain_fill, plural
from bemap.io import MESH_SUFFIXES, read_mesh, write_mesh
from bemap.jobs import register_job

OPTIONS = ("solver", "json", "ply", "plot", "fill")
PLOT = ("the two disk maps with the landmarks before and after the registration (the paper's "
        "Fig. 5.3)")


def add_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("source", help="the surface to move (its connectivity is kept)")
    p.add_argument("target", help="the surface to land on")
    p.add_argument("--landmarks", required=True, metavar="LM.json",
                   help="corresponding landmarks (format: docs/formats.md, Landmark files)")
    p.add_argument("-o", "--output", required=True,
                   help="the source's connectivity placed on the target (.obj .ply .off .stl)")


def run(args: argparse.Namespace) -> int:
    log = Progress(args)
    check_output_suffix(args.output, MESH_SUFFIXES, inputs=(args.source, args.target))
    if args.plot:
        check_output_suffix(args.plot, (".png",), inputs=(args.source, args.target, args.output))
    job = register_job(read_mesh(args.source), read_mesh(args.target), args.landmarks,
                       source_name=Path(args.source).stem, target_name=Path(args.target).stem,
                       fill_holes=plain_fill(args), backend=args.backend, log=log)
    reg = job.registration
    log(f"registered in {plural(reg.info['iterations'], 'step')}, "
        f"{plural(reg.info['folds'], 'fold')}")
    if args.plot:  # first: a failed picture leaves no output behind
        from bemap.viz import plot_registration

        plot_registration(args.plot, reg, job.landmarks)
    write_mesh(args.output, job.mesh, double=args.double)
    report = {"source": args.source, "target": args.target, "output": args.output, **job.report}
    if args.json:
        emit_json(report)
    elif not args.quiet:
        print(f"registered {args.source} onto {args.target}: landmark residual max "
              f"{100 * reg.info['interior_residual_max']:.3f} % of the target diagonal, "
              f"{plural(reg.info['folds'], 'fold')} -> {args.output}")
    return 0
