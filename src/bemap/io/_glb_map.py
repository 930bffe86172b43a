"""A surface and its map as a static glTF 2.0 binary: POSITION, NORMAL, TEXCOORD_0.

The mesh stands as it is (no node transform), one primitive, one plain material; the map
is ``TEXCOORD_0`` with glTF's v axis (origin at the top-left: ``v = 1 - t``), so that a
texture lands as it does through the OBJ's ``vt``. `bemap.io.read_mesh` and
`bemap.io.read_uv` read it back.
"""

from __future__ import annotations

import json
import struct
from pathlib import Path
from typing import Any

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.operators.geometry import vertex_normals

__all__: list[str] = []


def write_glb_map(path: Path, V: FloatArray, F: IndexArray, uv: FloatArray | None,
                  uv_space: str | None = None, double: bool = False) -> None:
    """Write `V`, `F` and per-vertex texture coordinates `uv` (texture space) to `path`.

    `uv_space` is recorded in the asset's ``extras`` (``"bemap uv-space texture"``);
    `double` is refused by the caller (glTF holds float32).
    """
    V32 = np.ascontiguousarray(V, dtype=np.float32)
    F32 = np.ascontiguousarray(F, dtype=np.uint32)
    N32 = np.ascontiguousarray(vertex_normals(np.asarray(V, dtype=np.float64),
                                              np.asarray(F, dtype=np.int64)), dtype=np.float32)
    chunks: list[bytes] = []
    views: list[dict[str, Any]] = []
    accessors: list[dict[str, Any]] = []

    def add(arr: np.ndarray, target: int, acc: dict[str, Any]) -> int:
        offset = sum(len(c) for c in chunks)
        data = arr.tobytes()
        chunks.append(data + b"\x00" * (-len(data) % 4))
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(data),
                      "target": target})
        accessors.append({**acc, "bufferView": len(views) - 1})
        return len(accessors) - 1

    attributes = {
        "POSITION": add(V32, 34962, {"componentType": 5126, "count": len(V32), "type": "VEC3",
                                      "min": V32.min(0).tolist(), "max": V32.max(0).tolist()}),
        "NORMAL": add(N32, 34962, {"componentType": 5126, "count": len(N32), "type": "VEC3"}),
    }
    if uv is not None:
        st = np.asarray(uv, dtype=np.float64)
        T32 = np.ascontiguousarray(np.column_stack([st[:, 0], 1.0 - st[:, 1]]),
                                   dtype=np.float32)
        attributes["TEXCOORD_0"] = add(T32, 34962, {"componentType": 5126,
                                                    "count": len(T32), "type": "VEC2"})
    indices = add(F32.ravel(), 34963, {"componentType": 5125, "count": int(F32.size),
                                       "type": "SCALAR"})
    asset: dict[str, Any] = {"version": "2.0", "generator": "bemap"}
    if uv_space is not None:
        asset["extras"] = {"bemap": f"bemap uv-space {uv_space}"}
    gltf = {
        "asset": asset, "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [{"name": "bemap", "mesh": 0}],
        "meshes": [{"name": "bemap map", "primitives": [
            {"attributes": attributes, "indices": indices, "mode": 4, "material": 0}]}],
        "materials": [{"name": "bemap", "doubleSided": True, "pbrMetallicRoughness": {
            "baseColorFactor": [0.8, 0.8, 0.8, 1.0], "metallicFactor": 0.0,
            "roughnessFactor": 0.8}}],
        "buffers": [{"byteLength": sum(len(c) for c in chunks)}],
        "bufferViews": views, "accessors": accessors,
    }
    js = json.dumps(gltf, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    binary = b"".join(chunks)
    with open(path, "wb") as fh:
        fh.write(struct.pack("<4sII", b"glTF", 2, 12 + 8 + len(js) + 8 + len(binary)))
        fh.write(struct.pack("<I4s", len(js), b"JSON") + js)
        fh.write(struct.pack("<I4s", len(binary), b"BIN\x00") + binary)
