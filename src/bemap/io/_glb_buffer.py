"""The binary chunk of a glTF 2.0 file, built one buffer view at a time, and the file."""

from __future__ import annotations

import json
import struct
from typing import Any

import numpy as np

__all__ = ["ARRAY_BUFFER", "ELEMENT_ARRAY_BUFFER", "FLOAT", "UNSIGNED_INT", "GlbBuffer"]

#: bufferView targets: vertex attributes and indices
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
#: accessor component types
FLOAT, UNSIGNED_INT = 5126, 5125


class GlbBuffer:
    """One glTF buffer and its views and accessors, appended in order (4-byte aligned).

    Examples
    --------
    >>> buf = GlbBuffer()
    >>> buf.vec3(np.zeros((3, 3)))
    0
    >>> gltf = {"asset": {"version": "2.0"}}
    >>> glb = buf.encode(gltf)
    >>> glb[:4], len(glb) % 4
    (b'glTF', 0)
    """

    def __init__(self) -> None:
        self.chunks: list[bytes] = []
        self.views: list[dict[str, Any]] = []
        self.accessors: list[dict[str, Any]] = []
        self._size = 0

    def view(self, arr: np.ndarray, target: int | None = None) -> int:
        """Append `arr`'s bytes as a buffer view; its index."""
        data = np.ascontiguousarray(arr).tobytes()
        view: dict[str, Any] = {"buffer": 0, "byteOffset": self._size, "byteLength": len(data)}
        if target is not None:
            view["target"] = target
        self.chunks.append(data + b"\x00" * (-len(data) % 4))
        self._size += len(self.chunks[-1])
        self.views.append(view)
        return len(self.views) - 1

    def accessor(self, arr: np.ndarray, target: int | None, acc: dict[str, Any]) -> int:
        """Append `arr` as a view and `acc` (``componentType``, ``count``, ``type``, ...)
        as its accessor; the accessor's index."""
        acc = {**acc, "bufferView": self.view(arr, target)}
        self.accessors.append(acc)
        return len(self.accessors) - 1

    def scalars(self, arr: np.ndarray, target: int | None = None, *,
                bounds: bool = False) -> int:
        """A SCALAR accessor of `arr` (float32, or uint32 for indices), min and max with
        `bounds` (what an animation's time input needs)."""
        kind = UNSIGNED_INT if arr.dtype == np.uint32 else FLOAT
        acc: dict[str, Any] = {"componentType": kind, "count": int(arr.size), "type": "SCALAR"}
        if bounds:
            acc.update(min=[float(arr.min())], max=[float(arr.max())])
        return self.accessor(arr, target, acc)

    def vec3(self, a: np.ndarray, bounds: bool = True) -> int:
        """A float32 VEC3 vertex attribute (with its min and max: POSITION needs them)."""
        a = np.ascontiguousarray(a, dtype=np.float32)
        acc: dict[str, Any] = {"componentType": FLOAT, "count": len(a), "type": "VEC3"}
        if bounds:
            acc.update(min=a.min(0).tolist(), max=a.max(0).tolist())
        return self.accessor(a, ARRAY_BUFFER, acc)

    def sparse_vec3(self, d: np.ndarray, tol: float) -> int:
        """A zero-based VEC3 accessor holding only the rows of `d` over `tol` (max norm)."""
        d32 = np.asarray(d, dtype=np.float32)
        idx = np.flatnonzero(np.abs(d32).max(axis=1) > tol).astype(np.uint32)
        if idx.size == 0:      # glTF needs one entry at least: a zero
            idx = np.zeros(1, dtype=np.uint32)
        lo = np.minimum(d32[idx].min(0), 0.0) if idx.size < len(d32) else d32[idx].min(0)
        hi = np.maximum(d32[idx].max(0), 0.0) if idx.size < len(d32) else d32[idx].max(0)
        self.accessors.append({
            "componentType": FLOAT, "count": len(d32), "type": "VEC3",
            "min": [float(x) for x in lo], "max": [float(x) for x in hi],
            "sparse": {"count": int(idx.size),
                       "indices": {"bufferView": self.view(idx), "componentType": UNSIGNED_INT},
                       "values": {"bufferView": self.view(np.ascontiguousarray(d32[idx]))}}})
        return len(self.accessors) - 1

    def encode(self, gltf: dict[str, Any]) -> bytes:
        """The .glb file: `gltf` with this buffer, its views and accessors, then the
        binary chunk."""
        gltf["buffers"] = [{"byteLength": self._size}]
        gltf["bufferViews"] = self.views
        gltf["accessors"] = self.accessors
        js = json.dumps(gltf, separators=(",", ":")).encode()
        js += b" " * (-len(js) % 4)
        binary = b"".join(self.chunks)
        total = 12 + 8 + len(js) + 8 + len(binary)
        return (struct.pack("<4sII", b"glTF", 2, total)
                + struct.pack("<I4s", len(js), b"JSON") + js
                + struct.pack("<I4s", len(binary), b"BIN\x00") + binary)
