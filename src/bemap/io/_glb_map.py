"""A surface and its map as a static glTF 2.0 binary: POSITION, NORMAL, TEXCOORD_0.

The mesh stands as it is (no node transform), one primitive, one plain material; the map
is ``TEXCOORD_0`` with glTF's v axis (origin at the top-left: ``v = 1 - t``), so that a
texture lands as it does through the OBJ's ``vt``. `bemap.io.read_mesh` and
`bemap.io.read_uv` read it back.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.io._glb_buffer import ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER, FLOAT, GlbBuffer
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
    buf = GlbBuffer()
    attributes = {"POSITION": buf.vec3(V32), "NORMAL": buf.vec3(N32, bounds=False)}
    if uv is not None:
        st = np.asarray(uv, dtype=np.float64)
        T32 = np.ascontiguousarray(np.column_stack([st[:, 0], 1.0 - st[:, 1]]),
                                   dtype=np.float32)
        attributes["TEXCOORD_0"] = buf.accessor(T32, ARRAY_BUFFER, {
            "componentType": FLOAT, "count": len(T32), "type": "VEC2"})
    indices = buf.scalars(F32.ravel(), ELEMENT_ARRAY_BUFFER)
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
    }
    with open(path, "wb") as fh:
        fh.write(buf.encode(gltf))
