"""Paired A/B timing of bemap's disk maps: this checkout against another source tree (a benchmark).

Each run is a fresh process that maps the mesh once (the first call, with its set-up), then
three more times (warm); A (this checkout's ``src``) and B (``--baseline``, e.g. the ``src`` of
``git archive`` of an older commit) alternate, and each ratio A / B is taken pair by pair, so a
machine that drifts during the call still compares like with like. Medians are printed.

    python bench/ab_maps.py MESH... --baseline /tmp/old/src [--pairs 5] [--methods conformal ...]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"

CHILD = r"""
import statistics, sys, time, warnings
warnings.simplefilter("ignore")
import bemap
m = bemap.read_mesh(sys.argv[1])
fn = getattr(bemap, sys.argv[2] + "_disk_map")
t = time.perf_counter(); fn(m); first = time.perf_counter() - t
warm = []
for _ in range(3):
    t = time.perf_counter(); fn(m); warm.append(time.perf_counter() - t)
print(first, statistics.median(warm))
"""


def _run(src: Path, mesh: str, method: str) -> tuple[float, float]:
    env = {**os.environ, "PYTHONPATH": str(src)}
    out = subprocess.run([sys.executable, "-c", CHILD, mesh, method], env=env, check=True,
                         capture_output=True, text=True).stdout.split()
    return float(out[0]), float(out[1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("meshes", nargs="+")
    ap.add_argument("--baseline", type=Path, required=True, help="the other tree's src folder")
    ap.add_argument("--pairs", type=int, default=5)
    ap.add_argument("--methods", nargs="+", default=["conformal", "equiareal", "balanced"])
    args = ap.parse_args()
    print("| mesh | map | first call A / B s | ratio | warm A / B s | ratio |")
    print("|---|---|---:|---:|---:|---:|")
    for mesh in args.meshes:
        for method in args.methods:
            a, b = [], []
            for _ in range(args.pairs):
                a.append(_run(SRC, mesh, method))
                b.append(_run(args.baseline, mesh, method))
            med = [statistics.median(x[i] for x in runs) for runs in (a, b) for i in (0, 1)]
            r0 = statistics.median(x[0] / y[0] for x, y in zip(a, b, strict=True))
            r1 = statistics.median(x[1] / y[1] for x, y in zip(a, b, strict=True))
            print(f"| {Path(mesh).stem} | {method} | {med[0]:.3f} / {med[2]:.3f} | {r0:.3f} "
                  f"| {med[1]:.3f} / {med[3]:.3f} | {r1:.3f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
