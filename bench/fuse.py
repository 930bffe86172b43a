"""Head-face fusion on the real pair (a benchmark): the ICT head and the face scans.

Runs ``bemap fuse`` in fresh processes for the built-in pair and for each scan of
``../shared/meshes/faces_scans/`` with landmarks, fused into
``faces_ict/ict_head_neutral.ply``, and prints one table: wall seconds, the face
region's size, the seam report (gap and first-ring step as % of the head's
bounding-box diagonal, the normal jump across the seam against the head's own),
landmark residuals, folds and peak memory. Renders go to ``bench/out/``.

    python bench/fuse.py [--scans chy_1 chy_4 ...]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from _child import run_bemap

MESHES = Path(__file__).resolve().parents[2] / "shared" / "meshes"


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scans", nargs="*", default=[f"chy_{k}" for k in range(1, 9)] + ["lch"])
    args = ap.parse_args()
    out = Path(__file__).parent / "out"
    out.mkdir(parents=True, exist_ok=True)
    head = MESHES / "faces_ict" / "ict_head_neutral.ply"
    runs = [("builtin", [])]
    if head.is_file():
        for s in args.scans:
            runs.append((s, [str(head), str(MESHES / "faces_scans" / f"{s}.ply"),
                             "--head-landmarks",
                             f"{MESHES / 'faces_ict' / 'ict_landmarks_multipie68.json'}#multipie68",
                             "--face-landmarks",
                             str(MESHES / "faces_scans" / "face_scan_landmarks.json")]))
    else:
        print(f"{MESHES} not found: the built-in pair only", file=sys.stderr)
    rows = ["| face -> head | wall s | S vertices | seam gap % | first-ring step % | "
            "normal jump deg (head alone) | landmark residual max % | registration folds | "
            "flipped faces | peak MiB |", "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for name, argv in runs:
        rc, r, err, wall = run_bemap(["fuse", *argv, "-o", str(out / f"fused_{name}.ply"),
                                      "--plot", str(out / f"fused_{name}.png")])
        if rc != 0:
            rows.append(f"| {name} | failed: {err.strip().splitlines()[-1]} |")
            continue
        target = "bemap head" if name == "builtin" else "ICT head"
        rows.append(f"| {name} -> {target} | {wall:.1f} | {r['region_vertices']} | "
                    f"{100 * r['seam_gap']:.3f} | {100 * r['seam_ring_step']:.3f} | "
                    f"{r['normal_jump_deg']:.1f} ({r['normal_jump_before_deg']:.1f}) | "
                    f"{100 * r['landmark_residual_max']:.3f} | {r['registration_folds']} | "
                    f"{r['flipped_faces']} | {r['peak_mib']:.0f} |")
        print(rows[-1], file=sys.stderr, flush=True)
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
