"""Where a map's UVs live: the unit disk, or texture space [0, 1]^2, and how a file says so."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bemap._typing import FloatArray

__all__ = ["UV_SPACES", "from_texture_space", "to_texture_space", "uv_space_of"]

UV_SPACES = ("texture", "disk")


def to_texture_space(uv: FloatArray) -> FloatArray:
    """(n, 2) disk coordinates in [-1, 1]^2 -> texture coordinates in [0, 1]^2.

    Examples
    --------
    >>> to_texture_space(np.array([[-1.0, 0.0], [1.0, 1.0]])).tolist()
    [[0.0, 0.5], [1.0, 1.0]]
    """
    return (np.asarray(uv, dtype=np.float64) + 1.0) / 2.0


def from_texture_space(st: FloatArray) -> FloatArray:
    """(n, 2) texture coordinates in [0, 1]^2 -> the disk coordinates they encode."""
    return 2.0 * np.asarray(st, dtype=np.float64) - 1.0


def _uv_comment(uv_space: str | None) -> str:
    return "" if uv_space is None else f"bemap uv-space {uv_space}"




def _file_uv_space(p: Path, suffix: str) -> str | None:
    """The uv space a bemap-written file records in its header (None if it says nothing)."""
    try:
        with open(p, "rb") as fh:
            head = fh.read(4096)
    except OSError:
        return None
    if suffix == ".csv":
        first = head.split(b"\n", 1)[0].strip().lower()
        return {b"s,t": "texture", b"u,v": "disk"}.get(first)
    for space in UV_SPACES:
        if _uv_comment(space).encode() in head:
            return space
    return None




def uv_space_of(path: str | Path, values: FloatArray, uv_space: str = "auto") -> str:
    """Where a file's UVs live: `uv_space` itself, or for ``"auto"`` what a bemap-written
    file records, else ``"texture"`` when every value lies in [0, 1] (a disk map in disk
    coordinates always has negative ones), else ``"disk"``."""
    if uv_space != "auto":
        return uv_space
    p = Path(path)
    recorded = _file_uv_space(p, p.suffix.lower())
    U = np.asarray(values, dtype=np.float64)
    return recorded or ("texture" if U.size and np.isfinite(U).all() and U.min() >= 0.0
                        and U.max() <= 1.0 else "disk")


def _csv_header_rows(p: Path) -> int:
    with open(p, encoding="utf-8", errors="replace") as fh:
        first = fh.readline()
    try:
        [float(x) for x in first.split(",")]
    except ValueError:
        return 1
    return 0
