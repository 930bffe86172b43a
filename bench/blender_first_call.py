"""What the first unwrap in a Blender session costs beyond the map itself: the add-on's
imports (numpy, SciPy, bemap, the sparse solver's runtime).

Installs the add-on from its zip in background Blender (``tests/blender/run_addon.py``, the
Lion case), times the operator's first call and the same call again on the same object,
and prints both (CPU and wall seconds); the difference is the first call's import cost.

    python bench/blender_first_call.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    blender = shutil.which("blender")
    if blender is None:
        print("blender is not installed here", file=sys.stderr)
        return 1
    import bemap
    from bemap.cli import main as bemap_main

    tmp = Path(tempfile.mkdtemp())
    assert bemap_main(["blender-addon", "-o", str(tmp / "bemap_addon.zip"), "-q"]) == 0
    lion = bemap.read_mesh(ROOT / "tests" / "data" / "chinese_lion.ply")
    np.savez(tmp / "lion.npz", vertices=lion.vertices, faces=lion.faces)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env.update(BLENDER_USER_CONFIG=str(tmp / "config"), BLENDER_USER_SCRIPTS=str(tmp / "s"),
               BEMAP_TIME_AGAIN="1")
    rows = []
    for _ in range(args.repeats):
        out = tmp / "lion.json"
        subprocess.run([blender, "-b", "--factory-startup", "--python",
                        str(ROOT / "tests" / "blender" / "run_addon.py"), "--",
                        str(tmp / "bemap_addon.zip"), "lion", str(out), str(tmp / "lion.npz")],
                       capture_output=True, text=True, timeout=600, env=env, check=False)
        r = json.loads(out.read_text())
        rows.append((r["first_call"], r["second_call"]))
        out.unlink()
    med = {k: statistics.median(row[i][k] for row in rows) for i, k in
           ((0, "cpu_s"), (0, "wall_s"))}
    again = {k: statistics.median(row[1][k] for row in rows) for k in ("cpu_s", "wall_s")}
    print(f"Blender, the Lion ({lion.n_faces} faces), median of {args.repeats} sessions:")
    print("| call | CPU s | wall s |\n|---|---:|---:|")
    print(f"| first | {med['cpu_s']:.2f} | {med['wall_s']:.2f} |")
    print(f"| second | {again['cpu_s']:.2f} | {again['wall_s']:.2f} |")
    print(f"| first - second (imports, first solver call) | {med['cpu_s'] - again['cpu_s']:.2f} "
          f"| {med['wall_s'] - again['wall_s']:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
