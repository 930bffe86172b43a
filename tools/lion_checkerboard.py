"""Make docs/lion_checkerboard.png: the Chinese Lion (tests/data, Apache-2.0) textured with a
checkerboard through its conformal, balanced and equiareal maps.

Usage: python tools/lion_checkerboard.py [OUT.png]
"""

from __future__ import annotations

import sys
from pathlib import Path

import bemap
from bemap.viz import plot_checkerboard

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs" / "lion_checkerboard.png"
    mesh = bemap.read_mesh(ROOT / "tests" / "data" / "chinese_lion.ply")
    maps = []
    for result in (bemap.conformal_disk_map(mesh), bemap.balanced_disk_map(mesh),
                   bemap.equiareal_disk_map(mesh)):
        maps.append((f"{result.method}, beta = {result.beta:.3f}", result.uv))
    plot_checkerboard(out, mesh.vertices, mesh.faces, maps, panel=360)
    print(out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
