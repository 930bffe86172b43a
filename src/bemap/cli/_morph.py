"""``bemap morph M0 M1 [M2 ...] --landmarks LM.json -o DIR``: morph through registered surfaces."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from bemap.applications.landmarks import (
    MOUTH_LAYOUTS,
    MOUTH_LIST_SIZES,
    inner_lips,
    mouth_layout,
)
from bemap.applications.morph import (
    build_morph,
    interpolate_frames,
    stale_frames,
    write_frames,
)
from bemap.applications.palette import MATERIALS
from bemap.applications.register import read_landmarks
from bemap.cli._common import (
    GLB_MAX_FRAMES,
    Progress,
    UsageError,
    check_output_suffix,
    emit_json,
    int_arg,
    plural,
    size_arg,
)
from bemap.errors import LandmarkError
from bemap.io import read_mesh, write_glb

OPTIONS = ("json", "glb", "ply")


def add_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("meshes", nargs="+", help="two or more surfaces; the first is the reference")
    p.add_argument("--landmarks", required=True, metavar="LM.json",
                   help="landmark sets keyed by file stem (format: docs/formats.md, Landmark "
                        "files)")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="output folder")
    p.add_argument("--frames", type=int_arg("frames"), default=50,
                   help="frames in the sequence (default 50)")
    p.add_argument("--interpolation", choices=("auto", "linear", "pchip"), default="auto",
                   help="in-between surfaces: linear homotopies, or pchip (piecewise cubic, no "
                        "overshoot) through all keyframes; auto: linear for two surfaces, pchip "
                        "for more")
    p.add_argument("--mouth", choices=("auto", "none", *sorted(MOUTH_LAYOUTS)), default="auto",
                   help="make the mouth a real opening: the first surface's landmark list is in "
                        "this layout (ibug51: the 68-point layout without the jaw, as the chy "
                        "scans; ibug68), whose inner-lip points trace the closed lips to cut; "
                        "auto (the default): the layout whose point count the list has exactly "
                        "(a usage error when its points do not read as a face in that order), "
                        "else none; none: the surface stays closed over the mouth")
    p.add_argument("--vertices", type=int_arg("vertices"), default=None,
                   help="vertices of the common remesh (default: the first surface's)")
    p.add_argument("--format", choices=("ply", "obj"), default="ply", help="frame files")
    p.add_argument("--no-frames", action="store_true", help="skip the per-frame mesh files")
    p.add_argument("--mp4", action="store_true", help="also render morph.mp4 off screen")
    p.add_argument("--fps", type=int_arg("fps"), default=25,
                   help="frames per second of the video and the glTF animation (default 25)")
    p.add_argument("--size", type=size_arg, default=None,
                   help="video size WxH, with --mp4 (default 640x480)")


def run(args: argparse.Namespace) -> int:
    log = Progress(args)
    if len(args.meshes) < 2:
        raise UsageError("give at least two surfaces")
    if args.glb and args.frames > GLB_MAX_FRAMES:
        raise UsageError(f"--glb takes at most {GLB_MAX_FRAMES} frames (the documented limit: "
                         f"a glTF's morph targets grow with their square), got {args.frames}")
    out = Path(args.output)
    if out.exists() and not out.is_dir():
        raise UsageError(f"-o {out} is an existing file; morph writes a folder of frames: "
                         "name a folder (it is created if missing)")
    if args.glb:
        glb = Path(args.glb)
        if glb.parent.resolve() != out.resolve():  # the output folder is created below
            check_output_suffix(args.glb, (".glb",), inputs=tuple(args.meshes))
        elif glb.suffix.lower() != ".glb":
            check_output_suffix(args.glb, (".glb",))
    if args.size is not None and not args.mp4:
        raise UsageError("--size sets the video's size: it goes with --mp4 (the frames are "
                         "meshes, they have no size)")
    if args.double and args.format != "ply":
        raise UsageError(f"--double writes PLY frames in float64; --format {args.format} has no "
                         "float32 / float64 choice: drop --double or use --format ply")
    w, h = args.size or (640, 480)
    meshes = [read_mesh(p) for p in args.meshes]
    stems = [Path(p).stem for p in args.meshes]
    lms = [read_landmarks(args.landmarks, m, meshes[0], source_name=s, target_name=stems[0])
           for m, s in zip(meshes[1:], stems[1:], strict=True)]
    mouth = None
    layout = None if args.mouth in ("none", "auto") else args.mouth
    if args.mouth == "auto":
        try:
            layout = mouth_layout(args.landmarks, meshes[0], stems[0])
        except LandmarkError as exc:   # a layout's count in another order: say --mouth
            raise UsageError(str(exc)) from None
        if layout is not None:
            log(f"mouth: {stems[0]}'s landmark list has the {MOUTH_LIST_SIZES[layout]} points "
                f"of the {layout} layout: its inner lips are cut as the opening (--mouth none "
                "keeps the surface closed)")
    if layout is not None:
        try:
            mouth = inner_lips(args.landmarks, meshes[0], stems[0], layout)
        except LandmarkError as exc:
            raise UsageError(str(exc)) from None
    morph = build_morph(meshes, lms, n_vertices=args.vertices, mouth=mouth, progress=log)
    t = np.linspace(morph.times[0], morph.times[-1], args.frames)
    frames = interpolate_frames(morph, t, method=args.interpolation)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    surface = morph.surface_faces
    # the face surface and, with --mouth, the opening as a part of its own
    parts = ({"skin": surface, "backdrop": morph.opening} if morph.opening.size
             else {"skin": np.arange(len(morph.faces))})
    frame_files: list[Path] = []
    if not args.no_frames:   # frame files hold the face surface only
        used = np.unique(morph.faces[surface])
        frame_files = write_frames(out, np.searchsorted(used, morph.faces[surface]),
                                   frames[:, used], suffix=f".{args.format}", double=args.double)
        written += [str(p) for p in frame_files]
    # the folder holds this run's frames only: an earlier run's frame files are removed
    stale = stale_frames(out, frame_files)
    for p in stale:
        p.unlink()
    if stale:
        log(f"removed {plural(len(stale), 'frame file')} of an earlier run from {out} "
            f"(first {stale[0].name})")
    if args.glb:
        write_glb(args.glb, morph.faces, frames, np.arange(len(t)) / args.fps, parts=parts,
                  materials=MATERIALS)
        written.append(str(args.glb))
    if args.mp4:
        from bemap.viz import render_mp4

        render_mp4(out / "morph.mp4", morph.faces, frames, fps=args.fps, size=(w, h), parts=parts,
                   materials=MATERIALS,
                   progress=lambda i, n: log(f"rendered frame {i}/{n}") if i % 10 == 0 or i == n
                   else None)
        written.append(str(out / "morph.mp4"))
    report = {"surfaces": args.meshes, "frames": args.frames, "vertices": int(frames.shape[1]),
              "faces": len(morph.faces),
              "mouth": layout,
              "mouth_split_vertices": morph.info[0].get("mouth_split_vertices"),
              "mouth_backdrop_faces": morph.info[0].get("mouth_backdrop_faces"),
              "registrations": [
                  {k: v for k, v in info.items() if k not in ("disk_residual", "lambdas")}
                  for info in morph.info], "written": len(written),
              "removed_stale_frames": len(stale), "output": str(out)}
    if args.json:
        emit_json(report)
    elif not args.quiet:
        worst = max(info["interior_residual_max"] for info in morph.info)
        print(f"morph of {len(meshes)} surfaces: {plural(args.frames, 'frame')} of "
              f"{frames.shape[1]} vertices, largest landmark residual {100 * worst:.3f} % of the "
              f"diagonal, {plural(len(written), 'file')} -> {out}")
    return 0
