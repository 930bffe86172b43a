"""``bemap demo``: the whole disk-map job on a surface bemap generates itself."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from bemap.cli._common import Progress, UsageError
from bemap.io import atomic_path, strict_json, write_map, write_mesh
from bemap.metrics.distortion import distortion_summary
from bemap.parameterization import parameterize_disk
from bemap.shapes import relief

OPTIONS = ()


def add_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("-o", "--output", "--output-dir", dest="output_dir", default="bemap-demo",
                   help="folder for the outputs (default: ./bemap-demo)")
    p.add_argument("--rings", type=int, default=60,
                   help="resolution of the generated surface (default 60: 21,961 vertices)")
    p.add_argument("--no-video", action="store_true",
                   help="skip the closing broadcast video of a classical line")


def run(args: argparse.Namespace) -> int:
    log = Progress(args)
    if args.rings < 4 or args.rings > 400:
        raise UsageError(f"--rings must lie in [4, 400], got {args.rings}")
    out = Path(args.output_dir)
    if out.exists() and not out.is_dir():
        raise UsageError(f"-o {out} is an existing file; the demo writes a folder: name a "
                         "folder (it is created if missing, reused if it exists)")
    out.mkdir(parents=True, exist_ok=True)
    mesh = relief(args.rings)
    log(f"generated relief surface: {mesh.n_vertices} vertices, {mesh.n_faces} faces")
    write_mesh(out / "relief.ply", mesh)
    maps = {}
    for name in ("conformal", "balanced", "equiareal"):
        maps[name] = parameterize_disk(mesh, name)
        log(f"{name}: beta = {maps[name].beta:.4f} in {maps[name].seconds['total']:.2f} s")
    write_map(out / "relief_balanced.obj", mesh, maps["balanced"].uv)
    write_map(out / "relief_balanced_disk.obj", mesh, maps["balanced"].uv, flat=True)
    from bemap.viz import plot_disk_maps

    plot_disk_maps(out / "relief_maps.png", list(maps.values()), title="bemap demo: relief")
    rows = {}
    print(f"{'map':<10} {'beta':>7} {'angle mean':>11} {'angle SD':>9} {'area SD':>8} "
          f"{'folds':>6} {'seconds':>8}")
    for name, m in maps.items():
        s = distortion_summary(mesh, m.uv)
        rows[name] = {"beta": m.beta, "energy": m.energy, **s, "seconds": m.seconds["total"]}
        print(f"{name:<10} {m.beta:7.4f} {s['angle_mean']:11.3f} {s['angle_sd']:9.3f} "
              f"{s['area_sd']:8.4f} {s['folds']:6d} {m.seconds['total']:8.2f}")
    with atomic_path(out / "report.json") as tmp:
        tmp.write_text(json.dumps(strict_json(rows), indent=2, allow_nan=False))
    print(f"wrote {out}/relief.ply, relief_balanced.obj (UVs), relief_balanced_disk.obj, "
          "relief_maps.png, report.json")
    if args.no_video:
        return 0
    try:
        import imageio_ffmpeg  # noqa: F401
        import pypinyin  # noqa: F401
        import pyvista  # noqa: F401
    except ImportError:
        print("the broadcast video needs the extra: pip install 'bemap[broadcast]'")
        return 0
    from bemap.applications.broadcast import broadcast
    from bemap.applications.fuse import builtin_pair, face_direction, fuse
    from bemap.viz import plot_fusion

    pair = builtin_pair()   # the ICT FaceKit head and a face of another identity
    fu = fuse(pair.head, pair.face, pair.head_landmarks, pair.face_landmarks, progress=log)
    write_mesh(out / "fused_head.ply", fu.mesh)
    plot_fusion(out / "fusion.png", pair.head.faces, pair.head.vertices, fu.mesh.vertices,
                fu.region.vertices, fu.weights, view=face_direction(pair.head, fu.region))
    print(f"fused the built-in face into the built-in head: seam step "
          f"{100 * fu.report['seam_ring_step']:.3f} % of the diagonal -> {out}/fused_head.ply, "
          "fusion.png")
    line = "床前明月光，疑是地上霜。"
    b = broadcast(line, out / "broadcast.mp4", progress=log)
    print(f"broadcast of {line}: {len(b.frames)} frames ({len(b.frames) / b.fps:.1f} s) -> "
          f"{out}/broadcast.mp4 and broadcast.srt")
    b = broadcast(line, out / "talking_head.mp4", framing="head", subtitles="none",
                  progress=log)
    print(f"the same line, the whole head -> {out}/talking_head.mp4")
    return 0
