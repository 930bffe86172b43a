"""glTF 2.0 binary (``.glb``): an animated surface as morph targets and a weight track.

Two layouts, one writer: `write_glb` stores a frame sequence (one target per frame, the
animation stepping through them), `write_glb_blendshapes` a linear blendshape model (one
target per shape, the animation driving their weights: every frame exactly the model's,
in a file the size of the shapes, not of the frames). Targets are sparse accessors that
hold only the vertices a target moves: by more than `POSITION_TOLERANCE` of the surface's
size (a micrometre on a head), or turns the normal of by more than `NORMAL_TOLERANCE`.
"""

from __future__ import annotations

import json
import os
import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.io._atomic import atomic_path
from bemap.io._material import Material, resolve_parts
from bemap.operators.geometry import facing_rotation, vertex_normals

__all__ = ["NORMAL_TOLERANCE", "POSITION_TOLERANCE", "GlbCamera", "srgb_to_linear", "write_glb",
           "write_glb_blendshapes"]

#: a target's position change under this fraction of the base's box diagonal is not stored
POSITION_TOLERANCE = 2e-6
#: a target's normal change (unit normals) under this is not stored (0.06 degrees)
NORMAL_TOLERANCE = 1e-3


@dataclass(frozen=True)
class GlbCamera:
    """A perspective camera to store with the scene (glTF ``cameras``).

    Attributes
    ----------
    centre : (3,) float array
        The point it looks at, in the input's coordinates (it is placed on the
        surface's view direction, +y up, like the videos of `bemap.viz.render_mp4`).
    distance : float
        From `centre`, input units.
    yfov : float
        Vertical field of view, radians.
    aspect : float
        Width over height.
    """

    centre: tuple[float, float, float]
    distance: float
    yfov: float
    aspect: float


def srgb_to_linear(c: FloatArray) -> FloatArray:
    """Display (sRGB) colour components to the linear ones glTF's ``baseColorFactor`` takes.

    Examples
    --------
    >>> srgb_to_linear(np.array([0.0, 0.5, 1.0])).round(4).tolist()
    [0.0, 0.214, 1.0]
    """
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def write_glb(path: str | os.PathLike[str], faces: IndexArray, frames: FloatArray,
              times: FloatArray, *, parts: Mapping[str, IndexArray] | None = None,
              materials: Mapping[str, Material] | None = None,
              view: FloatArray | None = None, camera: GlbCamera | None = None,
              vertex_colors: Mapping[str, FloatArray] | None = None) -> None:
    """A glTF 2.0 binary with one morph target per frame and an animation through them.

    The base mesh is frame 0 with per-vertex normals; target i holds frame i minus
    frame 0 in positions and normals (smooth shading in every frame), only where they
    differ (sparse accessors, `POSITION_TOLERANCE`, `NORMAL_TOLERANCE`); the animation
    drives the weights with one-hot keys at each frame time, interpolated linearly, from
    0 to the last time (its frame count and rate in the animation's ``extras``). Each part
    is a primitive with its own non-metal
    material, all parts sharing the vertices; the node turns the surface to face +z with
    +y up, centred at the origin (`facing_rotation`), where viewers put their default
    camera.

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
        `bemap.applications.palette.MATERIALS`). Colours are display (sRGB) colours,
        stored linear as glTF asks, so viewers show what the videos show.
    view : (3,) float array, optional
        The direction the surface looks (default: frame 0's mean normal).
    camera : GlbCamera, optional
        A camera to store with the scene (the video's framing).
    vertex_colors : dict of str to (n, 3) float arrays, optional
        Per part, a display (sRGB) colour per vertex (``COLOR_0``, stored linear, with a
        white base colour), as `bemap.viz.render_mp4` draws it.

    Raises
    ------
    ValueError
        A part with no material, a face index out of range, or faces in no part.
    """
    X = np.asarray(frames, dtype=np.float64)
    k = len(X)
    W = np.zeros((k, max(k - 1, 1)))
    W[np.arange(1, k), np.arange(k - 1)] = 1.0
    _write(path, faces, X[0], X[1:] - X[0], W, times, shapes=X[1:], names=None,
           parts=parts, materials=materials, view=view, extent=X, camera=camera,
           vertex_colors=vertex_colors)


def write_glb_blendshapes(path: str | os.PathLike[str], faces: IndexArray, base: FloatArray,
                          offsets: FloatArray, weights: FloatArray, times: FloatArray, *,
                          names: Sequence[str] | None = None,
                          parts: Mapping[str, IndexArray] | None = None,
                          materials: Mapping[str, Material] | None = None,
                          view: FloatArray | None = None,
                          camera: GlbCamera | None = None,
                          rotations: FloatArray | None = None,
                          pivot: FloatArray | None = None,
                          vertex_colors: Mapping[str, FloatArray] | None = None) -> None:
    """A glTF 2.0 binary of a linear blendshape model and its weights over time.

    Frame j of the animation is ``base + sum_s weights[j, s] offsets[s]`` (to
    `POSITION_TOLERANCE` per shape), as glTF morph targets blend; each shape's normal
    target is the change of the vertex normals that shape alone makes (the usual
    approximation of a blend's normals). The weights are keyed at `times` and interpolated
    linearly. Everything else is as in
    `write_glb`.

    Parameters
    ----------
    path : str or path
    faces : (m, 3) int array
    base : (n, 3) float array
    offsets : (s, n, 3) float array
    weights : (k, s) float array
    times : (k,) float array
        Seconds, increasing.
    names : sequence of str, optional
        The shapes' names (the mesh's ``extras.targetNames``, which Blender and
        three.js show).
    parts, materials, view, camera, vertex_colors
        As in `write_glb`.
    rotations : (k, 3, 3) float array, optional
        A rigid turn of the whole surface per frame about `pivot` (a head's motion),
        applied after the blend: stored as an animated node, exact.
    pivot : (3,) float array, optional
        With `rotations` (default: the base's box centre).

    Raises
    ------
    ValueError
        Shapes that disagree (offsets, weights, names), or bad parts as in `write_glb`.
    """
    B = np.asarray(base, dtype=np.float64)
    D = np.asarray(offsets, dtype=np.float64)
    Wt = np.asarray(weights, dtype=np.float64)
    if D.ndim != 3 or D.shape[1:] != B.shape or Wt.ndim != 2 or Wt.shape[1] != len(D):
        raise ValueError(f"expected offsets (s, {len(B)}, 3) and weights (k, s), got "
                         f"{D.shape} and {Wt.shape}")
    if names is not None and len(names) != len(D):
        raise ValueError(f"expected {len(D)} shape names, got {len(names)}")
    turn = None
    if rotations is not None:
        Rk = np.asarray(rotations, dtype=np.float64)
        if Rk.shape != (len(Wt), 3, 3):
            raise ValueError(f"expected rotations ({len(Wt)}, 3, 3), got {Rk.shape}")
        p = (B.min(axis=0) + B.max(axis=0)) / 2 if pivot is None else np.asarray(pivot, float)
        turn = (Rk, p)
    _write(path, faces, B, D, Wt, times, shapes=B[None] + D, names=names, parts=parts,
           materials=materials, view=view, extent=B[None], camera=camera, turn=turn,
           vertex_colors=vertex_colors)


def _write(path: str | os.PathLike[str], faces: IndexArray, base: np.ndarray,
           deltas: np.ndarray, weights: np.ndarray, times: FloatArray, *,
           shapes: np.ndarray, names: Sequence[str] | None,
           parts: Mapping[str, IndexArray] | None, materials: Mapping[str, Material] | None,
           view: FloatArray | None, extent: np.ndarray, camera: GlbCamera | None,
           turn: tuple[np.ndarray, np.ndarray] | None = None,
           vertex_colors: Mapping[str, FloatArray] | None = None) -> None:
    F = np.ascontiguousarray(faces, dtype=np.uint32)
    F64 = np.asarray(faces, dtype=np.int64)
    parts_, mats = resolve_parts(len(F), parts, materials)
    R = facing_rotation(base, F64, view=view)
    centre = (extent.min(axis=(0, 1)) + extent.max(axis=(0, 1))) / 2
    if camera is not None:
        centre = np.asarray(camera.centre, dtype=np.float64)
    n0 = vertex_normals(base, F64)
    T = np.asarray(times, dtype=np.float32)
    blobs: list[bytes] = []
    views: list[dict[str, Any]] = []
    accessors: list[dict[str, Any]] = []

    def put(arr: np.ndarray, target: int | None = None) -> int:
        offset = sum(len(b) for b in blobs)
        data = np.ascontiguousarray(arr).tobytes()
        blobs.append(data + b"\x00" * (-len(data) % 4))
        view_: dict[str, Any] = {"buffer": 0, "byteOffset": offset, "byteLength": len(data)}
        if target is not None:
            view_["target"] = target
        views.append(view_)
        return len(views) - 1

    def add(arr: np.ndarray, target: int | None, acc: dict[str, Any]) -> int:
        acc["bufferView"] = put(arr, target)
        accessors.append(acc)
        return len(accessors) - 1

    def vec3(a: np.ndarray, bounds: bool = True) -> int:
        a = np.ascontiguousarray(a, dtype=np.float32)
        acc = {"componentType": 5126, "count": len(a), "type": "VEC3"}
        if bounds:
            acc.update(min=a.min(0).tolist(), max=a.max(0).tolist())
        return add(a, 34962, acc)

    def sparse_vec3(d: np.ndarray, tol: float) -> int:
        """A zero-based VEC3 accessor holding only the rows of `d` over `tol` (max norm)."""
        d32 = np.asarray(d, dtype=np.float32)
        idx = np.flatnonzero(np.abs(d32).max(axis=1) > tol).astype(np.uint32)
        if idx.size == 0:      # glTF needs one entry at least: a zero
            idx = np.zeros(1, dtype=np.uint32)
        lo = np.minimum(d32[idx].min(0), 0.0) if idx.size < len(d32) else d32[idx].min(0)
        hi = np.maximum(d32[idx].max(0), 0.0) if idx.size < len(d32) else d32[idx].max(0)
        accessors.append({
            "componentType": 5126, "count": len(d32), "type": "VEC3",
            "min": [float(x) for x in lo], "max": [float(x) for x in hi],
            "sparse": {"count": int(idx.size),
                       "indices": {"bufferView": put(idx), "componentType": 5125},
                       "values": {"bufferView": put(np.ascontiguousarray(d32[idx]))}}})
        return len(accessors) - 1

    i_pos = vec3(base)
    i_nrm = vec3(n0, bounds=False)
    targets = []
    tol = POSITION_TOLERANCE * float(np.linalg.norm(np.ptp(base, axis=0)))
    for d, x in zip(deltas, shapes, strict=True):  # over targets
        dn = vertex_normals(x, F64) - n0
        targets.append({"POSITION": sparse_vec3(d, tol),
                        "NORMAL": sparse_vec3(dn, NORMAL_TOLERANCE)})
    gltf_materials: list[dict[str, Any]] = []
    prims = []
    colour_of: dict[int, int] = {}   # parts that share one colour array share its accessor
    for name, idx in parts_.items():
        Fi = F[idx]
        i_idx = add(Fi.ravel(), 34963, {"componentType": 5125, "count": int(Fi.size),
                                        "type": "SCALAR"})
        m = mats[name]
        rgb = srgb_to_linear(np.asarray(m.color[:3]))
        attributes = {"POSITION": i_pos, "NORMAL": i_nrm}
        if vertex_colors is not None and name in vertex_colors:
            rgb = np.ones(3)
            key = id(vertex_colors[name])
            if key not in colour_of:
                lin = srgb_to_linear(np.asarray(vertex_colors[name], dtype=np.float64))
                colour_of[key] = vec3(np.clip(lin, 0, 1), bounds=False)
            attributes["COLOR_0"] = colour_of[key]
        material: dict[str, Any] = {
            "name": name, "doubleSided": True, "pbrMetallicRoughness": {
                "baseColorFactor": [*(float(c) for c in rgb), float(m.color[3])],
                "metallicFactor": 0.0, "roughnessFactor": float(m.roughness)}}
        if m.color[3] < 1.0:
            material["alphaMode"] = "BLEND"
        gltf_materials.append(material)
        prim: dict[str, Any] = {"attributes": attributes, "indices": i_idx, "mode": 4,
                                "material": len(gltf_materials) - 1}
        if targets:
            prim["targets"] = targets
        prims.append(prim)
    mesh: dict[str, Any] = {"primitives": prims, "name": "bemap morph"}
    if targets:
        mesh["weights"] = [0.0] * len(targets)
        if names is not None:
            mesh["extras"] = {"targetNames": [str(s) for s in names]}
    from scipy.spatial.transform import Rotation

    node: dict[str, Any] = {"name": "bemap",
                            "rotation": [float(q) for q in Rotation.from_matrix(R).as_quat()],
                            "translation": [float(t) for t in -(R @ centre)]}
    nodes: list[dict[str, Any]] = [node]
    mesh_node = 0
    if turn is None:
        node["mesh"] = 0
    else:   # facing frame -> the turn about the pivot (animated) -> the mesh, shifted back
        node["children"] = [1]
        nodes.append({"name": "bemap turn", "translation": [float(x) for x in turn[1]],
                      "children": [2]})
        nodes.append({"name": "bemap surface", "mesh": 0,
                      "translation": [float(-x) for x in turn[1]]})
        mesh_node = 2
    gltf: dict[str, Any] = {
        "asset": {"version": "2.0", "generator": "bemap"},
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": nodes, "meshes": [mesh],
        "materials": gltf_materials,
    }
    if camera is not None:   # on +z of the facing frame, looking down -z: glTF's default
        gltf["cameras"] = [{"type": "perspective", "name": "bemap video", "perspective": {
            "yfov": float(camera.yfov), "aspectRatio": float(camera.aspect),
            "znear": float(camera.distance) / 100, "zfar": float(camera.distance) * 100}}]
        nodes.append({"camera": 0, "name": "bemap video camera",
                      "translation": [0.0, 0.0, float(camera.distance)]})
        gltf["scenes"][0]["nodes"].append(len(nodes) - 1)
    if targets and len(T):
        Wk = np.ascontiguousarray(weights, dtype=np.float32)
        i_t = add(T, None, {"componentType": 5126, "count": len(T), "type": "SCALAR",
                            "min": [float(T.min())], "max": [float(T.max())]})
        i_w = add(Wk.ravel(), None, {"componentType": 5126, "count": int(Wk.size),
                                     "type": "SCALAR"})
        fps = (len(T) - 1) / float(T[-1] - T[0]) if len(T) > 1 and T[-1] > T[0] else None
        samplers = [{"input": i_t, "output": i_w, "interpolation": "LINEAR"}]
        channels = [{"sampler": 0, "target": {"node": mesh_node, "path": "weights"}}]
        if turn is not None:
            q = Rotation.from_matrix(turn[0]).as_quat().astype(np.float32)
            q[np.flatnonzero(np.cumsum(np.r_[0, np.sign((q[1:] * q[:-1]).sum(1)) < 0]) % 2)] *= -1
            i_q = add(np.ascontiguousarray(q).ravel(), None,
                      {"componentType": 5126, "count": len(q), "type": "VEC4"})
            samplers.append({"input": i_t, "output": i_q, "interpolation": "LINEAR"})
            channels.append({"sampler": 1, "target": {"node": 1, "path": "rotation"}})
        gltf["animations"] = [{"name": "morph", "samplers": samplers, "channels": channels,
                               "extras": {"frames": len(T), "fps": fps,
                                          "seconds": float(T[-1] - T[0])}}]
    gltf["buffers"] = [{"byteLength": sum(len(b) for b in blobs)}]
    gltf["bufferViews"] = views
    gltf["accessors"] = accessors
    js = json.dumps(gltf, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    binary = b"".join(blobs)
    total = 12 + 8 + len(js) + 8 + len(binary)
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fh.write(struct.pack("<4sII", b"glTF", 2, total))
        fh.write(struct.pack("<I4s", len(js), b"JSON") + js)
        fh.write(struct.pack("<I4s", len(binary), b"BIN\x00") + binary)
