"""What a part of a surface looks like: the one material model glTF and the video share."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from bemap._typing import IndexArray

__all__ = ["CLAY", "Material", "resolve_parts"]


@dataclass(frozen=True)
class Material:
    """A non-metal PBR material (glTF ``pbrMetallicRoughness`` with metallic 0).

    Attributes
    ----------
    color : (4,) tuple of float
        Linear RGBA in [0, 1]; alpha < 1 is blended (glTF ``alphaMode`` BLEND).
    roughness : float
        In [0, 1].
    unlit : bool
        Drawn in its flat colour, without lighting (glTF ``KHR_materials_unlit``): a
        backdrop that should read as depth, not as a lit surface.
    """

    color: tuple[float, float, float, float]
    roughness: float
    unlit: bool = False

    def __post_init__(self) -> None:
        c = np.asarray(self.color, dtype=np.float64)
        if c.shape != (4,) or not np.all(np.isfinite(c)) or c.min() < 0 or c.max() > 1:
            raise ValueError(f"a material colour is 4 numbers (RGBA) in [0, 1], got {self.color!r}")
        if not 0.0 <= float(self.roughness) <= 1.0:
            raise ValueError(f"a material roughness is in [0, 1], got {self.roughness!r}")


#: the material of a surface written without parts: a warm clay, lit well from any side
CLAY = Material((0.80, 0.62, 0.50, 1.0), 0.55)


def resolve_parts(n_faces: int, parts: Mapping[str, IndexArray] | None,
                  materials: Mapping[str, Material] | None, *, cover: bool = True
                  ) -> tuple[dict[str, IndexArray], dict[str, Material]]:
    """The parts to draw and their materials, checked.

    Parameters
    ----------
    n_faces : int
    parts : dict of str to (m_i,) int arrays, optional
        Face indices per part (default: every face in one part, ``"surface"``).
    materials : dict of str to Material, optional
        A material per part name (default: `CLAY` for every part).
    cover : bool, optional
        Every face must be in a part (a file that holds the whole surface); False for a
        picture, which draws the parts given and leaves the other faces out.

    Returns
    -------
    parts : dict of str to (m_i,) int64 arrays
    materials : dict of str to Material
        One entry per part, in the order of `parts`.

    Raises
    ------
    ValueError
        A part with no material, a face index out of range, or (`cover`) a face in no
        part.
    """
    if parts is None:
        parts = {"surface": np.arange(n_faces)}
    out = {name: np.asarray(idx, dtype=np.int64).ravel() for name, idx in parts.items()}
    if materials is None:
        mats = {name: CLAY for name in out}
    else:
        unknown = sorted(set(out) - set(materials))
        if unknown:
            raise ValueError(f"no material for parts {unknown}; given: {sorted(materials)}")
        mats = {name: materials[name] for name in out}
    covered = np.zeros(n_faces, dtype=bool)
    for name, idx in out.items():
        if idx.size and (idx.min() < 0 or idx.max() >= n_faces):
            raise ValueError(f"part {name!r} names faces outside 0..{n_faces - 1}")
        covered[idx] = True
    if cover and not covered.all():
        raise ValueError(f"{int((~covered).sum())} faces belong to no part")
    return out, mats
