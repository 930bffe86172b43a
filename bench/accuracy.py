"""Accuracy of bemap's disk maps beside the public MATLAB peers (a benchmark, not a test).

For every mesh of ``shared/meshes/disk/`` and ``shared/meshes/faces_scans/`` it runs
the conformal, balanced and equiareal maps in the default mode and with ``--paper``
(Algorithm 1 as published) and prints, per mesh and method, the angle-difference
mean (4.1, degrees), the area-ratio SD (4.2), the folds (before and after the
fold repair, and which repair path was taken) and the seconds, beside the peer
numbers quoted below.

Peer numbers (``PEERS``) were measured outside this repository and are quoted, not
rerun here: Choi and Lui's ``disk_conformal_map`` (Fast Disk Conformal
Parameterization, J. Sci. Comput. 2015; Gary Choi's MATLAB code) and Yueh et al.'s
``DiskmapSEM`` (stretch energy minimization, J. Sci. Comput. 2019; Mei-Heng
Yueh's MATLAB code), both run in GNU Octave 7.3 and scored with ``bemap metrics``
on their ``(n, 2)`` maps, vertex order unchanged (bemap issue 12).

    python bench/accuracy.py [--out bench/out/accuracy.md] [--json bench/out/accuracy.jsonl]
                             [--only NAME ...] [--hard [--peers DIR]]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import bemap

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "meshes"
FOLDERS = ("disk", "faces_scans")

#: mesh: (Choi-Lui angle mean, SEM area-ratio SD or None when SEM returned its start map,
#: SEM folds)
PEERS: dict[str, tuple[float, float | None, int]] = {
    "chinese_lion": (1.419, 0.0091, 0),
    "chy_1": (0.563, 0.0105, 0),
    "human_face": (1.210, None, 0),
    "stanford_bunny_65k": (1.075, 0.0222, 6),
    "human_brain": (1.458, 0.0113, 0),
    "left_hand": (1.212, None, 0),
    "matterhorn": (0.380, 0.0030, 0),
}

METHODS = ("conformal", "balanced", "equiareal")


def run_one(mesh: bemap.TriMesh, method: str, paper: bool) -> dict:
    fn = getattr(bemap, f"{method}_disk_map")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t0 = time.perf_counter()
        r = fn(mesh, paper=paper)
        secs = time.perf_counter() - t0
    s = bemap.distortion_summary(mesh, r.uv)
    repair = r.info.get("fold_repair", {})
    return {"method": method, "paper": paper, "beta": r.beta, "angle_mean": s["angle_mean"],
            "area_sd": s["area_sd"], "folds": s["folds"],
            "folds_before_repair": r.info.get("folds_bem", s["folds"]),
            "repair_path": repair.get("path"),
            "before_repair": repair.get("measures_before"),
            "solver_recovered": bool(r.info.get("solver_recovered")), "seconds": secs}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None, help="also write the Markdown here")
    ap.add_argument("--json", type=Path, default=None, help="also write one JSON row per map")
    ap.add_argument("--only", nargs="*", default=None, help="mesh stems to run")
    ap.add_argument("--hard", action="store_true",
                    help="also the hard shapes (bench/hard_shapes.py) and, with --peers, "
                         "issue 23's targets on them")
    ap.add_argument("--peers", type=Path, default=None,
                    help="folder with the peers' repositories, for --hard (bench/peers.py)")
    args = ap.parse_args()
    if not SHARED.is_dir():
        raise SystemExit(f"{SHARED} is absent: this benchmark needs the shared meshes")
    paths = [p for f in FOLDERS for p in sorted((SHARED / f).glob("*.ply"))]
    if args.only:
        paths = [p for p in paths if p.stem in args.only]
    rows = []
    for path in paths:
        mesh = bemap.read_mesh(path)
        for method in METHODS:
            for paper in (False, True):
                row = {"mesh": f"{path.parent.name}/{path.stem}", "faces": mesh.n_faces,
                       **run_one(mesh, method, paper)}
                rows.append(row)
                print(json.dumps(row), flush=True)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text("".join(json.dumps(r) + "\n" for r in rows))
    md = table(rows)
    if args.hard:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from hard_shapes import measure, target_table

        hard = measure(args.peers)
        if args.peers is not None:
            md += "\n\n## Hard shapes: issue 23's targets\n\n" + target_table(hard) + "\n"
    print(md)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(md)


def _fmt_folds(row: dict) -> str:
    if row["folds_before_repair"] and not row["paper"]:
        return f"{row['folds']} ({row['folds_before_repair']} {row['repair_path']})"
    return str(row["folds"])


def table(rows: list[dict]) -> str:
    by = {(r["mesh"], r["method"], r["paper"]): r for r in rows}
    meshes = list(dict.fromkeys(r["mesh"] for r in rows))
    out = ["| mesh | faces | conformal angle mean: bemap / --paper / Choi-Lui | folds | "
           "equiareal area SD: bemap / --paper / SEM | folds | balanced beta*, angle mean, "
           "area SD: bemap / --paper | folds | s (c / b / e) |",
           "|---|---:|---|---|---|---|---|---|---|"]
    for m in meshes:
        c, cp = by[(m, "conformal", False)], by[(m, "conformal", True)]
        e, ep = by[(m, "equiareal", False)], by[(m, "equiareal", True)]
        b, bp = by[(m, "balanced", False)], by[(m, "balanced", True)]
        peer = PEERS.get(m.split("/")[1])
        cl = f"{peer[0]:.3f}" if peer else ""
        sem = "" if not peer else ("start map" if peer[1] is None else
                                  f"{peer[1]:.4f}" + (f" ({peer[2]} folds)" if peer[2] else ""))
        out.append(
            f"| {m} | {c['faces']} | **{c['angle_mean']:.3f}** / {cp['angle_mean']:.3f} / {cl} "
            f"| {_fmt_folds(c)} / {cp['folds']} "
            f"| **{e['area_sd']:.4f}** / {ep['area_sd']:.4f} / {sem} | {_fmt_folds(e)} / "
            f"{ep['folds']} "
            f"| {b['beta']:.3f}, {b['angle_mean']:.3f}, {b['area_sd']:.4f} / {bp['beta']:.3f}, "
            f"{bp['angle_mean']:.3f}, {bp['area_sd']:.4f} | {_fmt_folds(b)} / {bp['folds']} "
            f"| {c['seconds']:.1f} / {b['seconds']:.1f} / {e['seconds']:.1f} |")
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    main()
