"""Make docs/hard_shapes.png: the tree, the starfish and the worst shape of the hard family (the
starfish whose tips a conformal map puts at 1e-20), bemap's conformal and equiareal maps beside
Choi-Lui's and DiskmapSEM's (GNU Octave, see bench/peers.py).

Conformal maps are coloured by angle distortion, equiareal maps by |log area ratio|, each
pair on one scale; folded faces are red.

    python tools/make_hard_shapes_figure.py --peers DIR [OUT.png]
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.tri import Triangulation

import bemap
from bemap.metrics.distortion import angle_distortion
from bemap.operators.geometry import fold_faces
from bemap.shapes import starfish, tree

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))
from peers import run_peer  # noqa: E402


def _log_area(mesh: bemap.TriMesh, uv: np.ndarray) -> np.ndarray:
    a3 = mesh.double_areas / mesh.double_areas.sum()
    F = mesh.faces
    e1, e2 = uv[F[:, 1]] - uv[F[:, 0]], uv[F[:, 2]] - uv[F[:, 0]]
    a2 = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    a2 = a2 / a2.sum()
    return np.abs(np.log(np.maximum(a2, 1e-300) / a3))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", nargs="?", type=Path, default=ROOT / "docs" / "hard_shapes.png")
    ap.add_argument("--peers", type=Path, required=True)
    args = ap.parse_args()
    shapes = [("tree, 3 branchings", tree(3)), ("starfish, 5 arms L=2 r=0.15", starfish()),
              ("starfish, 5 arms L=3 r=0.1 (tips ~1e-20)", starfish(5, 3.0, 0.1, spacing=0.025))]
    fig, axes = plt.subplots(len(shapes), 5, figsize=(22, 4.6 * len(shapes)), squeeze=False)
    for row, (label, m) in enumerate(shapes):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            conf = bemap.conformal_disk_map(m).uv
            eq = bemap.equiareal_disk_map(m).uv
        cl, _, _ = run_peer(m, "choi_lui", args.peers)
        sem, _, _ = run_peer(m, "sem", args.peers)
        ax = axes[row, 0]
        ax.tripcolor(Triangulation(m.vertices[:, 0], m.vertices[:, 1], m.faces),
                     m.vertices[:, 2], cmap="Greys", shading="gouraud", rasterized=True)
        ax.set_title(f"{label}\n{m.n_faces:,} faces (seen from above, shaded by height)",
                     fontsize=10)
        panels = [("bemap conformal", conf, "angle"), ("Choi-Lui", cl, "angle"),
                  ("bemap equiareal", eq, "area"), ("DiskmapSEM", sem, "area")]
        vals = {name: (angle_distortion(m, uv).mean(axis=1) if kind == "angle"
                       else _log_area(m, uv)) for name, uv, kind in panels if uv is not None}
        vmax = {kind: max(float(np.percentile(vals[n], 99)) for n, _, k in panels
                          if k == kind and n in vals) for kind in ("angle", "area")}
        for col, (name, uv, kind) in enumerate(panels, start=1):
            ax = axes[row, col]
            if uv is None:
                ax.set_title(f"{name}: failed")
                continue
            tri = Triangulation(uv[:, 0], uv[:, 1], m.faces)
            pc = ax.tripcolor(tri, facecolors=vals[name], cmap="viridis" if kind == "angle"
                              else "magma", vmin=0, vmax=vmax[kind], edgecolors="none",
                              rasterized=True)
            flips = fold_faces(uv, m.faces)
            if flips.size:
                ax.tripcolor(Triangulation(uv[:, 0], uv[:, 1], m.faces[flips]),
                             facecolors=np.ones(flips.size), cmap="Reds", vmin=0, vmax=1,
                             edgecolors="red", linewidth=1.5)
            s = bemap.distortion_summary(m, uv)
            what = (f"angle mean {s['angle_mean']:.2f} deg" if kind == "angle"
                    else f"area SD {s['area_sd']:.3f}")
            folds = f"{s['folds']} fold" + ("" if s["folds"] == 1 else "s (red)" if s["folds"]
                                            else "s")
            ax.set_title(f"{name}: {what}, {folds}", fontsize=10)
            fig.colorbar(pc, ax=ax, fraction=0.046, pad=0.02).set_label(
                "angle distortion (deg)" if kind == "angle" else "|log area ratio|", fontsize=8)
        for ax in axes[row]:
            ax.set_aspect("equal")
            ax.set_axis_off()
    fig.tight_layout()
    fig.savefig(args.out, dpi=80)


if __name__ == "__main__":
    main()
