"""Packing disk maps of several islands into one texture square, [0, 1]^2.

Each island's disk gets a radius proportional to the square root of its surface area, so
that every island has the same texel density (texture area per surface area); the disks'
bounding squares, each with the margin around it, are packed by rectpack's MaxRects
(best short-side fit) on an integer grid, and the largest common scale that still packs is
found by bisection.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bemap._typing import FloatArray

__all__ = ["DiskPacking", "pack_disks"]

#: grid cells along the side of the texture square that the packer places squares on
PACK_RESOLUTION = 2048


@dataclass(frozen=True)
class DiskPacking:
    """Where each island's disk lies in [0, 1]^2.

    Attributes
    ----------
    centres : (k, 2) float array
        The centre of each disk.
    radii : (k,) float array
        Each disk's radius, proportional to the square root of its island's area.
    margin : float
        The least gap between two disks, and twice the least gap to the square's edge.
    coverage : float
        The texture area the disks cover, ``pi * sum(radii**2)``.
    """

    centres: FloatArray
    radii: FloatArray
    margin: float
    coverage: float

    def place(self, island: int, disk_uv: FloatArray) -> FloatArray:
        """(n, 2) texture coordinates of an island's disk map (unit-disk coordinates)."""
        return self.centres[island] + self.radii[island] * np.asarray(disk_uv, dtype=np.float64)


def _fits(sides: np.ndarray, resolution: int) -> np.ndarray | None:
    """(k, 2) lower-left grid corners of squares of `sides` packed into the grid, or None."""
    import rectpack

    packer = rectpack.newPacker(rotation=False, pack_algo=rectpack.MaxRectsBssf,
                                sort_algo=rectpack.SORT_LSIDE)
    for i, s in enumerate(sides.tolist()):
        packer.add_rect(s, s, rid=i)
    packer.add_bin(resolution, resolution)
    packer.pack()
    placed = packer.rect_list()
    if len(placed) != len(sides):
        return None
    out = np.zeros((len(sides), 2), dtype=np.int64)
    for _, x, y, _, _, rid in placed:
        out[rid] = (x, y)
    return out


def pack_disks(areas: FloatArray, *, margin: float = 0.01,
               resolution: int = PACK_RESOLUTION) -> DiskPacking:
    """Pack one disk per island into [0, 1]^2, radii proportional to sqrt(area).

    Parameters
    ----------
    areas : (k,) float array
        Each island's surface area (any unit), all positive.
    margin : float, optional
        Gap between islands as a fraction of the texture's side (default 0.01: about
        20 texels at 2048 x 2048), in [0, 0.25].
    resolution : int, optional
        The packer's grid.

    Returns
    -------
    DiskPacking

    Raises
    ------
    ValueError
        No areas, an area that is not positive and finite, or a margin out of range.

    Examples
    --------
    >>> p = pack_disks(np.array([4.0, 1.0]), margin=0.0)
    >>> float(p.radii[0] / p.radii[1])        # twice the radius: four times the area
    2.0
    >>> lo, hi = p.centres - p.radii[:, None], p.centres + p.radii[:, None]
    >>> bool(lo.min() >= 0 and hi.max() <= 1)
    True
    """
    A = np.asarray(areas, dtype=np.float64)
    if A.ndim != 1 or not A.size or not (np.isfinite(A).all() and (A > 0).all()):
        raise ValueError("expected a positive, finite surface area for every island")
    if not (np.isfinite(margin) and 0.0 <= margin <= 0.25):
        raise ValueError(f"the margin must lie in [0, 0.25] (a fraction of the texture's side), "
                         f"got {margin!r}")
    rel = np.sqrt(A / A.max())             # radius per unit scale, the largest island 1
    gap = int(np.ceil(margin * resolution))

    def sides(scale: float) -> np.ndarray:
        return np.maximum(np.ceil(2 * scale * rel * resolution).astype(np.int64), 1) + gap

    lo, hi = 0.0, 0.5 * (1.0 - margin)     # hi: the largest disk alone fills the square
    best = _fits(sides(hi), resolution)
    if best is None:
        best = _fits(sides(lo), resolution)
        if best is None:
            raise ValueError(f"{A.size} islands with a margin of {margin} do not fit in the "
                             "texture: use a smaller --margin")
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            placed = _fits(sides(mid), resolution)
            if placed is None:
                hi = mid
            else:
                lo, best = mid, placed
            if hi - lo < 0.5 / resolution:
                break
    else:
        lo = hi
    s = sides(lo)
    radii = lo * rel
    centres = (best + 0.5 * s[:, None]) / resolution
    return DiskPacking(centres, radii, float(margin), float(np.pi * (radii ** 2).sum()))
