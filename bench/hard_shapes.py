"""Hard shapes (a benchmark, issue 23): bemap's maps on long thin protrusions.

The family so far: `bemap.shapes.finger` (a tube of radius r and length L on the unit disk,
hemispherical tip), for growing L / r; the conformal factor falls off like exp(-L / r) up
the tube. Prints, per shape and method, the angle-difference mean (degrees), the area-ratio
SD, the folds, the seconds and why the iteration stopped (``info["stop"]``), beside the angle
mean of the exact conformal map (`finger_conformal_uv`, sampled at the vertices: the mesh's
own floor). No peers are run here yet: Choi-Lui and DiskmapSEM (GNU Octave) are the next step
of issue 23.

    python bench/hard_shapes.py [--segments 48]
"""

from __future__ import annotations

import argparse
import time
import warnings

import bemap
from bemap.shapes import finger, finger_conformal_uv

SHAPES = [(1.0, 0.2), (2.0, 0.2), (4.0, 0.2), (2.0, 0.1), (4.0, 0.1)]
METHODS = ("conformal", "balanced", "equiareal")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--segments", type=int, default=48)
    args = ap.parse_args()
    print("| shape | faces | exact conformal angle mean | method | beta | angle mean | area SD | "
          "folds | seconds | stop |")
    print("|---|---:|---:|---|---:|---:|---:|---:|---:|---|")
    for length, radius in SHAPES:
        m = finger(length, radius, segments=args.segments)
        exact = bemap.distortion_summary(m, finger_conformal_uv(m.vertices, length, radius))
        for method in METHODS:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                t0 = time.perf_counter()
                r = getattr(bemap, f"{method}_disk_map")(m)
                secs = time.perf_counter() - t0
            s = bemap.distortion_summary(m, r.uv)
            beta = "" if r.beta is None else f"{r.beta:.3f}"
            print(f"| finger L={length:g} r={radius:g} (L/r {length / radius:g}) | {m.n_faces:,} | "
                  f"{exact['angle_mean']:.3f} | {method} | {beta} | {s['angle_mean']:.3f} | "
                  f"{s['area_sd']:.4f} | {s['folds']} | {secs:.2f} | {r.info.get('stop', '')} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
