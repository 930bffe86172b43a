"""glTF 2.0 binary (``.glb``): an animated surface as morph targets, one per frame."""

from __future__ import annotations

import json
import os
import struct
from collections.abc import Mapping
from typing import Any

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.io._atomic import atomic_path
from bemap.io._material import Material, resolve_parts
from bemap.operators.geometry import facing_rotation, vertex_normals

__all__ = ["write_glb"]


def write_glb(path: str | os.PathLike[str], faces: IndexArray, frames: FloatArray,
              times: FloatArray, *, parts: Mapping[str, IndexArray] | None = None,
              materials: Mapping[str, Material] | None = None,
              view: FloatArray | None = None) -> None:
    """A glTF 2.0 binary with one morph target per frame and an animation through them.

    The base mesh is frame 0 with per-vertex normals; target i holds frame i minus
    frame 0 in positions and normals (smooth shading in every frame); the animation
    drives the weights with one-hot keys at each frame time, interpolated linearly,
    from 0 to the last time (its frame count and rate in the animation's ``extras``).
    Each part is a primitive with its own non-metal material, all parts sharing the
    vertices; the node turns the surface to face +z with +y up, centred
    at the origin (`facing_rotation`), where viewers put their default camera.

    Parameters
    ----------
    path : str or path
    faces : (m, 3) int array
    frames : (k, n, 3) float array
    times : (k,) float array
        Seconds, increasing.
    parts : dict of str to (m_i,) int arrays, optional
        Face indices per part (default: every face in one part, ``"surface"``).
    materials : dict of str to Material, optional
        A material per part (default: `CLAY`; the faces bemap animates use
        `bemap.applications.palette.MATERIALS`).
    view : (3,) float array, optional
        The direction the surface looks (default: frame 0's mean normal).

    Raises
    ------
    ValueError
        A part with no material, a face index out of range, or faces in no part.
    """
    F = np.ascontiguousarray(faces, dtype=np.uint32)
    F64 = np.asarray(faces, dtype=np.int64)
    X = np.asarray(frames, dtype=np.float64)
    parts_, mats = resolve_parts(len(F), parts, materials)
    R = facing_rotation(X[0], F64, view=view)
    centre = (X.min(axis=(0, 1)) + X.max(axis=(0, 1))) / 2
    base = np.ascontiguousarray(X[0], dtype=np.float32)
    n0 = vertex_normals(X[0], F64)
    normals0 = np.ascontiguousarray(n0, dtype=np.float32)
    T = np.asarray(times, dtype=np.float32)
    W = np.zeros((len(X), max(len(X) - 1, 1)), dtype=np.float32)
    for i in range(1, len(X)):
        W[i, i - 1] = 1.0
    blobs: list[bytes] = []
    views, accessors = [], []

    def add(arr: np.ndarray, target: int | None, acc: dict[str, Any]) -> int:
        offset = sum(len(b) for b in blobs)
        data = np.ascontiguousarray(arr).tobytes()
        blobs.append(data + b"\x00" * (-len(data) % 4))
        view_: dict[str, Any] = {"buffer": 0, "byteOffset": offset, "byteLength": len(data)}
        if target is not None:
            view_["target"] = target
        views.append(view_)
        acc["bufferView"] = len(views) - 1
        accessors.append(acc)
        return len(accessors) - 1

    def vec3(a: np.ndarray, bounds: bool = True) -> int:
        acc = {"componentType": 5126, "count": len(a), "type": "VEC3"}
        if bounds:
            acc.update(min=a.min(0).tolist(), max=a.max(0).tolist())
        return add(a, 34962, acc)

    i_pos = vec3(base)
    i_nrm = vec3(normals0, bounds=False)
    targets = []
    for i in range(1, len(X)):  # over frames
        dp = np.asarray(X[i] - X[0], dtype=np.float32)
        dn = np.asarray(vertex_normals(X[i], F64) - n0, dtype=np.float32)
        targets.append({"POSITION": vec3(dp), "NORMAL": vec3(dn, bounds=False)})
    gltf_materials: list[dict[str, Any]] = []
    prims = []
    for name, idx in parts_.items():
        Fi = F[idx]
        i_idx = add(Fi.ravel(), 34963, {"componentType": 5125, "count": int(Fi.size),
                                        "type": "SCALAR"})
        m = mats[name]
        material: dict[str, Any] = {
            "name": name, "doubleSided": True, "pbrMetallicRoughness": {
                "baseColorFactor": [float(c) for c in m.color], "metallicFactor": 0.0,
                "roughnessFactor": float(m.roughness)}}
        if m.color[3] < 1.0:
            material["alphaMode"] = "BLEND"
        gltf_materials.append(material)
        prim: dict[str, Any] = {"attributes": {"POSITION": i_pos, "NORMAL": i_nrm},
                                "indices": i_idx, "mode": 4,
                                "material": len(gltf_materials) - 1}
        if targets:
            prim["targets"] = targets
        prims.append(prim)
    mesh: dict[str, Any] = {"primitives": prims, "name": "bemap morph"}
    if targets:
        mesh["weights"] = [0.0] * len(targets)
    from scipy.spatial.transform import Rotation

    node = {"mesh": 0, "name": "bemap",
            "rotation": [float(q) for q in Rotation.from_matrix(R).as_quat()],
            "translation": [float(t) for t in -(R @ centre)]}
    gltf: dict[str, Any] = {
        "asset": {"version": "2.0", "generator": "bemap"},
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [node], "meshes": [mesh],
        "materials": gltf_materials,
        "buffers": [{"byteLength": sum(len(b) for b in blobs)}],
        "bufferViews": views, "accessors": accessors,
    }
    if targets:
        i_t = add(T, None, {"componentType": 5126, "count": len(T), "type": "SCALAR",
                            "min": [float(T.min())], "max": [float(T.max())]})
        i_w = add(W.ravel(), None, {"componentType": 5126, "count": int(W.size),
                                    "type": "SCALAR"})
        gltf["buffers"] = [{"byteLength": sum(len(b) for b in blobs)}]
        fps = (len(T) - 1) / float(T[-1] - T[0]) if len(T) > 1 and T[-1] > T[0] else None
        gltf["animations"] = [{"name": "morph", "samplers": [
            {"input": i_t, "output": i_w, "interpolation": "LINEAR"}],
            "channels": [{"sampler": 0, "target": {"node": 0, "path": "weights"}}],
            "extras": {"frames": len(T), "fps": fps, "seconds": float(T[-1] - T[0])}}]
    js = json.dumps(gltf, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    binary = b"".join(blobs)
    total = 12 + 8 + len(js) + 8 + len(binary)
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fh.write(struct.pack("<4sII", b"glTF", 2, total))
        fh.write(struct.pack("<I4s", len(js), b"JSON") + js)
        fh.write(struct.pack("<I4s", len(binary), b"BIN\x00") + binary)
