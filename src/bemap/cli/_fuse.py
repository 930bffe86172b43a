"""``bemap fuse HEAD FACE --head-landmarks A --face-landmarks B -o FUSED``: Section 5.4."""

from __future__ import annotations

import argparse
from pathlib import Path

from bemap.cli._common import (
    Progress,
    UsageError,
    check_output_suffix,
    emit_json,
    float_arg,
    int_arg,
    plain_fill,
    read_vertex_list,
)
from bemap.errors import require_extra
from bemap.io import MESH_SUFFIXES, read_mesh, write_mesh
from bemap.jobs import fill_report, prepare_holes

OPTIONS = ("solver", "json", "ply", "plot", "fill")
PLOT = ("the head before and after the fusion, seen from the face, and the blending weight w "
        "on the face region")


def add_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("head", nargs="?",
                   help="the head model (default: the built-in ICT FaceKit head, and FACE "
                        "a face of another identity)")
    p.add_argument("face", nargs="?", help="the scanned face, a disk (default: bemap's own face)")
    p.add_argument("--head-landmarks", metavar="A.json",
                   help="the head's landmark vertices (FILE or FILE#key; format: "
                        "docs/formats.md, Landmark files)")
    p.add_argument("--face-landmarks", metavar="B.json", help="the face's, in the same order")
    p.add_argument("-o", "--output", required=True,
                   help="the fused head, with the head's connectivity (.obj .ply .off .stl)")
    p.add_argument("--region", metavar="IDX",
                   help="the face region's head vertices (JSON list, or whitespace-separated "
                        "integers) instead of the landmark outline")
    p.add_argument("--margin", type=float_arg("margin"), default=None,
                   help="geodesic margin around the landmark outline, head units (default: "
                        "matched to the scanned face's extent)")
    p.add_argument("--lambda2", type=float_arg("lambda2"), default=0.03,
                   help="lambda^2 of (5.4) (default 0.03)")
    p.add_argument("--iterations", type=int_arg("iterations"), default=30,
                   help="steps of (5.4) at most")


def run(args: argparse.Namespace) -> int:
    from bemap.applications.fuse import fuse, pair_landmarks
    from bemap.applications.landmarks import read_landmark_list

    require_extra("potpourri3d", "fuse", "bemap fuse (geodesic distances)")
    log = Progress(args)
    check_output_suffix(args.output, MESH_SUFFIXES, inputs=_inputs(args))
    if args.plot:
        check_output_suffix(args.plot, (".png",), inputs=_inputs(args))
    if args.iterations < 1 or not args.lambda2 > 0:
        raise UsageError("--iterations and --lambda2 must be positive")
    if args.margin is not None and not args.margin >= 0:
        raise UsageError("--margin must be a non-negative length")
    note = "built-in pair: the ICT FaceKit head and a face of another identity"
    if args.head is None:
        if args.face is not None or args.head_landmarks or args.face_landmarks:
            raise UsageError("give HEAD and FACE with --head-landmarks and --face-landmarks, or "
                             "none of them for the built-in pair")
        from bemap.applications.fuse import builtin_pair

        pair = builtin_pair()   # the ICT FaceKit head and a face of another identity
        head, face, P, Q = pair.head, pair.face, pair.head_landmarks, pair.face_landmarks
    else:
        if args.face is None or not args.head_landmarks or not args.face_landmarks:
            raise UsageError("with a HEAD, give the FACE, --head-landmarks and --face-landmarks")
        head, face = read_mesh(args.head), read_mesh(args.face)
        P = read_landmark_list(args.head_landmarks, head, name=Path(args.head).stem)
        Q = read_landmark_list(args.face_landmarks, face, name=Path(args.face).stem)
        P, Q, note = pair_landmarks(P, Q)
    # the face's own vertices keep their indices (its landmarks stay true); patches after
    face, face_filled = prepare_holes(face, fill=plain_fill(args), log=log)
    region = read_vertex_list(args.region, head, name=Path(args.head or "head").stem,
                              what="region") if args.region else None
    log(f"{P.size} landmark pairs ({note})")
    fu = fuse(head, face, P, Q, lam2=args.lambda2, iterations=args.iterations,
              margin=args.margin, region_vertices=region, backend=args.backend, progress=log)
    if args.plot:  # first: a failed picture leaves no output behind
        from bemap.applications.fuse import face_direction
        from bemap.viz import plot_fusion

        eyes = None
        if args.head is None:   # the built-in head's eyeballs, moved with its fused eyes
            from bemap.applications.fuse import builtin_eyes, follow_eyes

            e = builtin_eyes()
            eyes = (e.faces, e.vertices, follow_eyes(e, head.vertices, fu.mesh.vertices),
                    e.colors)
        plot_fusion(args.plot, head.faces, head.vertices, fu.mesh.vertices, fu.region.vertices,
                    fu.weights, view=face_direction(head, fu.region), eyes=eyes)
    write_mesh(args.output, fu.mesh, double=args.double)
    r = fu.report
    report = {"head": args.head or "builtin", "face": args.face or "builtin",
              "output": args.output, "landmarks": int(P.size), "pairing": note, **r,
              **{f"face_{k}": v for k, v in fill_report(face_filled).items()}}
    if args.json:
        emit_json(report)
    elif not args.quiet:
        print(f"fused {report['face']} into {report['head']}: seam gap "
              f"{100 * r['seam_gap']:.3f} %, first-ring step {100 * r['seam_ring_step']:.3f} % "
              f"of the head diagonal, normal jump {r['normal_jump_deg']:.1f} deg (head alone "
              f"{r['normal_jump_before_deg']:.1f}), landmark residual max "
              f"{100 * r['landmark_residual_max']:.3f} % -> {args.output}")
    return 0


def _inputs(args: argparse.Namespace) -> tuple[str, ...]:
    return tuple(x for x in (args.head, args.face, getattr(args, "region", None)) if x)
