"""Registration against ground truth: the Surrey face model and ICT FaceKit (a benchmark).

Within each set every mesh shares one vertex order, so the true correspondence of
neutral vertex v is vertex v of the expression. Neutral is registered onto each
expression using only the landmark files (holes filled first, errors measured on
the original vertices), and compared in the same run with two baselines: the
disk maps aligned only by the best rotation (no landmark matching), and
nearest-vertex projection. Errors are distances to the true vertex divided by the
target's bounding-box diagonal.

    python bench/groundtruth.py [--out bench/out/groundtruth.md]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np
from _child import write_table
from scipy.spatial import cKDTree

from bemap import balanced_disk_map, fill_holes, read_mesh
from bemap.applications import Landmarks, register_landmarks, surface_points
from bemap.parameterization.kernels import to_complex, to_uv

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "meshes"


def sets() -> list[tuple[str, Path, list[Path], np.ndarray]]:
    out = []
    sfm = json.loads((SHARED / "faces_sfm/sfm_landmarks_ibug68.json").read_text())
    lm = np.array(sorted(set(sfm["ibug_to_vertex"].values())), dtype=np.int64)
    exprs = ["anger", "disgust", "fear", "happiness", "sadness", "surprise"]
    out.append(("SFM", SHARED / "faces_sfm/sfm_neutral.ply",
                [SHARED / f"faces_sfm/sfm_{e}.ply" for e in exprs], lm))
    ict = json.loads((SHARED / "faces_ict/ict_landmarks_multipie68.json").read_text())
    lm = np.array(sorted(set(ict["multipie68"])), dtype=np.int64)
    exprs = ["jawOpen", "smile", "mouthFunnel", "mouthPucker", "mouthStretch", "mouthFrown",
             "jawOpen_mouthClose"]
    out.append(("ICT", SHARED / "faces_ict/ict_face_neutral.ply",
                [SHARED / f"faces_ict/ict_face_{e}.ply" for e in exprs], lm))
    return out


def stats(err: np.ndarray) -> tuple[float, float]:
    return float(err.mean()), float(np.percentile(err, 95))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "out" / "groundtruth.md")
    args = ap.parse_args()
    if not SHARED.is_dir():
        print(f"the meshes are not here ({SHARED})", file=sys.stderr)
        return 1
    rows = ["| set | target | landmarks | registration mean | p95 | rotation-only mean | p95 "
            "| nearest vertex mean | p95 | folds | seconds |", "|---|---|---:|" + "---:|" * 8]
    warnings.simplefilter("ignore")
    for label, neutral_path, targets, lm in sets():
        src_raw = read_mesh(neutral_path)
        src = fill_holes(src_raw)
        n0 = src_raw.n_vertices
        f = balanced_disk_map(src.mesh)
        for tpath in targets:
            tgt_raw = read_mesh(tpath)
            tgt = fill_holes(tgt_raw)
            t0 = time.perf_counter()
            g = balanced_disk_map(tgt.mesh)
            reg = register_landmarks(src.mesh, tgt.mesh, Landmarks(lm, lm), f=f, g=g)
            secs = time.perf_counter() - t0
            truth = tgt_raw.vertices
            diag = float(np.linalg.norm(truth.max(0) - truth.min(0)))
            e_reg = np.linalg.norm(reg.mesh.vertices[:n0] - truth, axis=1) / diag
            fz, gz = to_complex(f.uv), to_complex(g.uv)
            c = np.vdot(fz[lm], gz[lm])
            X_rot, _, _ = surface_points(g, to_uv(fz * c / abs(c)))
            e_rot = np.linalg.norm(X_rot[:n0] - truth, axis=1) / diag
            _, idx = cKDTree(tgt_raw.vertices).query(src_raw.vertices)
            e_nn = np.linalg.norm(tgt_raw.vertices[idx] - truth, axis=1) / diag
            (a, b), (c1, d1), (e1, f1) = stats(e_reg), stats(e_rot), stats(e_nn)
            rows.append(f"| {label} | {tpath.stem} | {lm.size} | {a:.4f} | {b:.4f} | {c1:.4f} | "
                        f"{d1:.4f} | {e1:.4f} | {f1:.4f} | {reg.info['folds']} | {secs:.1f} |")
            print(rows[-1], file=sys.stderr, flush=True)
    write_table(rows, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
