"""Make docs/blender_lion.png: the Lion unwrapped inside Blender by bemap's add-on with its
three methods, each rendered by Blender (Cycles) with a checker through the new UVs.

Usage: python tools/blender_screenshots.py   (needs blender on the PATH)
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.image as mpimg
import matplotlib.pyplot as plt
import numpy as np

import bemap
from bemap.cli import main as bemap_main

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    out = ROOT / "docs" / "blender_lion.png"
    with tempfile.TemporaryDirectory() as tmp:
        t = Path(tmp)
        bemap_main(["blender-addon", "-o", str(t / "addon.zip"), "-q"])
        mesh = bemap.read_mesh(ROOT / "tests" / "data" / "chinese_lion.ply")
        np.savez(t / "lion.npz", vertices=mesh.vertices, faces=mesh.faces)
        fig, axes = plt.subplots(1, 3, figsize=(12, 3.9))
        for ax, method in zip(axes, ("CONFORMAL", "BALANCED", "EQUIAREAL"), strict=True):
            png = t / f"{method}.png"
            env = {**os.environ, "BEMAP_METHOD": method,
                   "BLENDER_USER_CONFIG": str(t / "config"),
                   "BLENDER_USER_SCRIPTS": str(t / "scripts")}
            res = subprocess.run(["blender", "-b", "--factory-startup", "--python",
                                  str(ROOT / "tests" / "blender" / "run_addon.py"), "--",
                                  str(t / "addon.zip"), "render", str(t / "r.json"),
                                  str(t / "lion.npz"), str(png)],
                                 env=env, capture_output=True, text=True, timeout=600)
            if not png.is_file():
                sys.exit(res.stdout[-2000:] + res.stderr[-2000:])
            line = next(ln for ln in res.stdout.splitlines() if ln.startswith("Info: bemap"))
            ax.imshow(mpimg.imread(png))
            ax.set_axis_off()
            stats = line.split(": ", 2)[2].replace("angle distortion mean", "angle mean")
            stats = stats.replace("area ratio SD", "area SD").replace(", angle", "\nangle")
            ax.set_title(f"{method.lower()}: {stats}", fontsize=9)
        fig.suptitle("the Lion unwrapped in Blender 3.4 by Unwrap to Disk (bemap), rendered "
                     "by Cycles with a checker through the new UVs", fontsize=10)
        fig.tight_layout()
        fig.savefig(out, dpi=110)
    print(out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
