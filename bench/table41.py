"""Table 4.1 of the paper reproduced by bemap, as Markdown (a benchmark, not a test).

Each (mesh, mode) runs in its own subprocess so its peak memory (max RSS) is its
own; seconds are medians over ``--repeats`` runs of the time from the loaded mesh
to the final map (the paper's "Time" column: initial map and beta* search
included, file reading and metrics excluded).

    python bench/table41.py [--repeats 3] [--out bench/out/table41.md]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from _child import write_table

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "meshes" / "disk"

# name: (faces, beta*, E, angle mean, angle SD, area mean, area SD, seconds)
PAPER = {
    "chinese_lion": ("Chinese Lion", 34421, 0.2649, 0.0057, 4.5252, 4.3976, 1.0029, 0.7534, 3.17),
    "stanford_bunny_65k": ("Stanford Bunny", 65221, 0.3336, 0.0044, 5.4930, 6.2576, 0.9772,
                           1.0856, 9.37),
    "human_brain": ("Human Brain", 96811, 0.2127, 0.0039, 4.3981, 4.8866, 1.0314, 2.3442, 19.77),
    "left_hand": ("Left Hand", 105860, 0.3315, 0.0045, 4.9991, 6.5568, 1.0258, 1.5960, 20.30),
}

CHILD = r"""
import json, resource, statistics, sys, warnings
from bemap import read_mesh, balanced_disk_map, distortion_summary
path, paper, repeats = sys.argv[1], sys.argv[2] == "1", int(sys.argv[3])
mesh = read_mesh(path)
secs = []
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    for _ in range(repeats):
        r = balanced_disk_map(mesh, paper=paper)
        secs.append(r.seconds["total"])
s = distortion_summary(mesh, r.uv)
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
for line in open("/proc/self/status"):  # VmHWM: this image only, not the forking parent's
    if line.startswith("VmHWM:"):
        peak = int(line.split()[1]) / 1024
print(json.dumps({"beta": r.beta, "energy": r.energy, "seconds": statistics.median(secs),
                  "all_seconds": secs, "evaluations": len(r.evaluations),
                  "factorizations": r.info["factorizations"] // repeats,
                  "peak_mib": peak, **s}))
"""


def run(path: Path, paper: bool, repeats: int) -> dict:
    out = subprocess.run([sys.executable, "-c", CHILD, str(path), "1" if paper else "0",
                          str(repeats)], check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "out" / "table41.md")
    args = ap.parse_args()
    if not SHARED.is_dir():
        print(f"the paper's meshes are not here ({SHARED}); nothing to measure", file=sys.stderr)
        return 1
    lines = [
        "| model | faces | mode | beta* | E_beta* | angle mean | angle SD | area mean | area SD "
        "| folds | g evals | seconds (median) | paper seconds | speed-up | peak MiB |",
        "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for key, (label, faces, beta, E, am, asd, rm, rsd, t) in PAPER.items():
        lines.append(f"| {label} | {faces:,} | paper's Table 4.1 | {beta:.4f} | {E:.4f} | {am:.4f}"
                     f" | {asd:.4f} | {rm:.4f} | {rsd:.4f} | 0 | 7-9 | {t:.2f} | {t:.2f} | 1.0 | |")
        for paper in (True, False):
            r = run(SHARED / f"{key}.ply", paper, args.repeats)
            mode = "bemap --paper" if paper else "bemap default"
            lines.append(
                f"| {label} | {faces:,} | {mode} | {r['beta']:.4f} | {r['energy']:.4f} | "
                f"{r['angle_mean']:.4f} | {r['angle_sd']:.4f} | {r['area_mean']:.4f} | "
                f"{r['area_sd']:.4f} | {r['folds']} | {r['evaluations']} | {r['seconds']:.2f} | "
                f"{t:.2f} | {t / r['seconds']:.1f} | {r['peak_mib']:.0f} |")
            print(lines[-1], file=sys.stderr, flush=True)
    write_table(lines, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
