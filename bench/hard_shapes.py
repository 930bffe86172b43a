"""Hard shapes (a benchmark, issue 23): bemap's maps on long thin protrusions, beside the peers.

The family, all bemap's own (`bemap.shapes`) except the shared hand:

* `finger`: a tube of radius r and length L on the unit disk with a hemispherical tip, for
  growing L / r; its exact conformal map (`finger_conformal_uv`, sampled at the vertices) is
  the mesh's own floor;
* `starfish`: a disk with five capsule arms, the tips mapped to about
  ``exp(-pi L / (2 r))`` of the disk by a conformal map (1e-9 for the first, 1e-20 for the
  second: below double precision, where no conformal disk map can be fold-free);
* `tree`: a trunk that branches three times;
* ``disk/left_hand`` from ``../shared/meshes`` when it is there (its fingers).

Per shape and method it prints the angle-difference mean (degrees), the area-ratio SD, the
folds, the seconds and how the last stage stopped (``info["convergence"]``), and with ``--peers``
(see ``bench/peers.py``: GNU Octave and the two peers' repositories) Choi-Lui's conformal map
and DiskmapSEM's equiareal map on the same mesh, then whether bemap's conformal angle mean
and equiareal area SD are at or below the peer's.

    python bench/hard_shapes.py [--peers DIR] [--json bench/out/hard_shapes.jsonl]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import bemap
from bemap.shapes import finger, finger_conformal_uv, starfish, tree

sys.path.insert(0, str(Path(__file__).resolve().parent))
from peers import default_peers, run_peer, score

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "meshes"
METHODS = ("conformal", "balanced", "equiareal")


def family() -> list[tuple[str, Callable[[], bemap.TriMesh], Callable | None]]:
    """(label, mesh factory, exact conformal map or None) for each shape."""
    out: list[tuple[str, Callable[[], bemap.TriMesh], Callable | None]] = []
    for length, radius in [(1.0, 0.2), (2.0, 0.2), (4.0, 0.2), (2.0, 0.1), (4.0, 0.1)]:
        out.append((f"finger L={length:g} r={radius:g} (L/r {length / radius:g})",
                    lambda length=length, radius=radius: finger(length, radius),
                    lambda V, length=length, radius=radius: finger_conformal_uv(V, length,
                                                                                radius)))
    out.append(("starfish, 5 arms L=2 r=0.15", lambda: starfish(5, 2.0, 0.15), None))
    out.append(("starfish, 5 arms L=3 r=0.1 (tips ~1e-20)",
                lambda: starfish(5, 3.0, 0.1, spacing=0.025), None))
    out.append(("tree, 3 branchings", lambda: tree(3), None))
    hand = SHARED / "disk" / "left_hand.ply"
    if hand.exists():
        out.append(("disk/left_hand (shared)", lambda: bemap.read_mesh(hand), None))
    return out


def _timed_map(mesh: bemap.TriMesh, method: str, **options: Any
               ) -> tuple[Any, dict[str, Any], float]:
    """One bemap map of `mesh`, its warnings silenced: (result, distortion summary, seconds)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t0 = time.perf_counter()
        r = getattr(bemap, f"{method}_disk_map")(mesh, **options)
        secs = time.perf_counter() - t0
    return r, bemap.distortion_summary(mesh, r.uv), secs


def measure(peers: Path | None) -> list[dict]:
    """Every shape's three maps (and the peers' with `peers`), printed as a table row by row."""
    rows = []
    print("| shape | faces | exact conformal angle mean | method | beta | angle mean | area SD | "
          "folds | seconds | last stage: stop | peer | peer angle mean | peer area SD | "
          "peer folds |")
    print("|---|---:|---:|---|---:|---:|---:|---:|---:|---|---|---:|---:|---:|")
    for label, make, exact_map in family():
        m = make()
        exact = ("" if exact_map is None else
                 f"{bemap.distortion_summary(m, exact_map(m.vertices))['angle_mean']:.3f}")
        row: dict = {"shape": label, "faces": m.n_faces}
        for method in METHODS:
            r, s, secs = _timed_map(m, method)
            conv = r.info["convergence"]
            row[method] = {"beta": r.beta, "angle_mean": s["angle_mean"], "area_sd": s["area_sd"],
                           "folds": int(s["folds"]), "seconds": secs, "convergence": conv,
                           "start": r.info.get("conformal_refinement", {}).get("start")}
            peer = {"conformal": "choi_lui", "equiareal": "sem"}.get(method)
            cells = ["", "", "", ""]
            if peer and peers is not None:
                uv, psecs, why = run_peer(m, peer, peers)
                ps = score(m, uv)
                row[peer] = {**ps, "seconds": psecs, **({"why": why} if uv is None else {})}
                cells = ([peer, "failed", why, ""] if ps["failed"] else
                         [peer, f"{ps['angle_mean']:.3f}", f"{ps['area_sd']:.4f}",
                          str(ps["folds"])])
            beta = "" if r.beta is None else f"{r.beta:.3f}"
            print(f"| {label} | {m.n_faces:,} | {exact} | {method} | {beta} | "
                  f"{s['angle_mean']:.3f} | {s['area_sd']:.4f} | {s['folds']} | {secs:.2f} | "
                  f"{conv['stage']}: {conv['stop']} | " + " | ".join(cells) + " |", flush=True)
        r, s, secs = _timed_map(m, "balanced", paper=True)
        row["balanced_paper"] = {"beta": r.beta, "angle_mean": s["angle_mean"],
                                 "area_sd": s["area_sd"], "folds": int(s["folds"]),
                                 "seconds": secs}
        print(f"| {label} | {m.n_faces:,} | {exact} | balanced --paper | {r.beta:.3f} | "
              f"{s['angle_mean']:.3f} | {s['area_sd']:.4f} | {s['folds']} | {secs:.2f} | "
              "published |  |  |  |  |", flush=True)
        rows.append(row)
    return rows


def balanced_gap(row: dict) -> float | None:
    """The largest relative difference of beta*, angle mean and area SD between the default
    balanced map and ``--paper``'s; None where ``--paper`` folds (no target there)."""
    b, p = row["balanced"], row["balanced_paper"]
    if p["folds"]:
        return None
    return max(abs(b[k] - p[k]) / abs(p[k]) for k in ("beta", "angle_mean", "area_sd"))


def _fmt(p: dict, key: str, digits: int) -> str:
    return "failed" if p["failed"] else f"{p[key]:.{digits}f} ({p['folds']})"


def _holds(b: dict, p: dict, key: str) -> str:
    if b["folds"]:
        return "**no** (folds)"
    if p["failed"] or b[key] <= p[key]:
        return "yes"
    return "tie (1e-5)" if b[key] <= p[key] * (1 + 1e-5) else "**no**"


def target_table(rows: list[dict]) -> str:
    """Issue 23's targets per shape: bemap's conformal angle mean and equiareal area SD at or
    below the peer's, fold-free, and the balanced map within 1 % of ``--paper`` wherever
    ``--paper`` is fold-free (rows measured with the peers)."""
    out = ["| shape | conformal angle mean: bemap / Choi-Lui (folds) | holds | "
           "equiareal area SD: bemap / SEM (folds) | holds | balanced: largest gap to "
           "--paper (beta*, angle mean, area SD) | holds |", "|---|---|---|---|---|---|---|"]
    for row in rows:
        c, e, cl, sem = row["conformal"], row["equiareal"], row["choi_lui"], row["sem"]
        gap = balanced_gap(row)
        folds = row["balanced"]["folds"]
        gap_cell = (f"--paper folds {row['balanced_paper']['folds']}" if gap is None
                    else f"{100 * gap:.2f} %")
        held = ("**no** (folds)" if folds else "yes" if gap is None or gap <= 0.01
                else "**no**")
        out.append(f"| {row['shape']} | {c['angle_mean']:.3f} ({c['folds']}) / "
                   f"{_fmt(cl, 'angle_mean', 3)} | {_holds(c, cl, 'angle_mean')} | "
                   f"{e['area_sd']:.4f} ({e['folds']}) / {_fmt(sem, 'area_sd', 4)} | "
                   f"{_holds(e, sem, 'area_sd')} | {gap_cell} | {held} |")
    return "\n".join(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--peers", type=Path, default=default_peers(),
                    help="folder with the peers' repositories (default: $BEMAP_PEERS); "
                         "without it the peers are not run")
    ap.add_argument("--json", type=Path, help="also write one JSON row per shape here")
    args = ap.parse_args()
    rows = measure(args.peers)
    if args.peers is not None:
        print("\n" + target_table(rows))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text("".join(json.dumps(r) + "\n" for r in rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
