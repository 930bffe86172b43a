"""glTF 2.0 binary (``.glb``): an animated surface as morph targets and a weight track.

Two layouts, one writer: `write_glb` stores a frame sequence (one target per frame, the
animation stepping through them), `write_glb_blendshapes` a linear blendshape model (one
target per shape, the animation driving their weights: every frame exactly the model's,
in a file the size of the shapes, not of the frames). Targets are sparse accessors that
hold only the vertices a target moves: by more than `POSITION_TOLERANCE` of the surface's
size (a micrometre on a head), or turns the normal of by more than `NORMAL_TOLERANCE`.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.io._atomic import atomic_path
from bemap.io._glb_buffer import ELEMENT_ARRAY_BUFFER, GlbBuffer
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
    """The scene both layouts share: the base with its targets (`deltas`, whose surfaces
    are `shapes`), one primitive per part, the facing frame, the camera and the weights
    track; written atomically to `path`."""
    F = np.ascontiguousarray(faces, dtype=np.uint32)
    F64 = np.asarray(faces, dtype=np.int64)
    parts_, mats = resolve_parts(len(F), parts, materials)
    R = facing_rotation(base, F64, view=view)
    centre = (extent.min(axis=(0, 1)) + extent.max(axis=(0, 1))) / 2
    if camera is not None:
        centre = np.asarray(camera.centre, dtype=np.float64)
    n0 = vertex_normals(base, F64)
    buf = GlbBuffer()
    attributes = {"POSITION": buf.vec3(base), "NORMAL": buf.vec3(n0, bounds=False)}
    targets = []
    tol = POSITION_TOLERANCE * float(np.linalg.norm(np.ptp(base, axis=0)))
    for d, x in zip(deltas, shapes, strict=True):  # over targets
        dn = vertex_normals(x, F64) - n0
        targets.append({"POSITION": buf.sparse_vec3(d, tol),
                        "NORMAL": buf.sparse_vec3(dn, NORMAL_TOLERANCE)})
    prims, gltf_materials = _primitives(buf, F, parts_, mats, attributes, targets,
                                        vertex_colors)
    mesh: dict[str, Any] = {"primitives": prims, "name": "bemap morph"}
    if targets:
        mesh["weights"] = [0.0] * len(targets)
        if names is not None:
            mesh["extras"] = {"targetNames": [str(s) for s in names]}
    nodes, mesh_node = _nodes(R, centre, turn)
    gltf: dict[str, Any] = {
        "asset": {"version": "2.0", "generator": "bemap"},
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": nodes, "meshes": [mesh],
        "materials": gltf_materials,
    }
    if any("extensions" in m for m in gltf_materials):
        gltf["extensionsUsed"] = ["KHR_materials_unlit"]
    if camera is not None:   # on +z of the facing frame, looking down -z: glTF's default
        gltf["cameras"] = [{"type": "perspective", "name": "bemap video", "perspective": {
            "yfov": float(camera.yfov), "aspectRatio": float(camera.aspect),
            "znear": float(camera.distance) / 100, "zfar": float(camera.distance) * 100}}]
        nodes.append({"camera": 0, "name": "bemap video camera",
                      "translation": [0.0, 0.0, float(camera.distance)]})
        gltf["scenes"][0]["nodes"].append(len(nodes) - 1)
    T = np.asarray(times, dtype=np.float32)
    if targets and len(T):
        gltf["animations"] = [_animation(buf, T, weights, turn, mesh_node)]
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fh.write(buf.encode(gltf))


def _primitives(buf: GlbBuffer, F: np.ndarray, parts: Mapping[str, IndexArray],
                mats: Mapping[str, Material], attributes: dict[str, int],
                targets: list[dict[str, int]],
                vertex_colors: Mapping[str, FloatArray] | None
                ) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """One primitive and one material per part; parts that share one colour array share
    its accessor."""
    gltf_materials: list[dict[str, Any]] = []
    prims = []
    colour_of: dict[int, int] = {}
    for name, idx in parts.items():
        Fi = F[idx]
        i_idx = buf.scalars(Fi.ravel(), ELEMENT_ARRAY_BUFFER)
        m = mats[name]
        rgb = srgb_to_linear(np.asarray(m.color[:3]))
        attrs = dict(attributes)
        if vertex_colors is not None and name in vertex_colors:
            rgb = np.ones(3)
            key = id(vertex_colors[name])
            if key not in colour_of:
                lin = srgb_to_linear(np.asarray(vertex_colors[name], dtype=np.float64))
                colour_of[key] = buf.vec3(np.clip(lin, 0, 1), bounds=False)
            attrs["COLOR_0"] = colour_of[key]
        material: dict[str, Any] = {
            "name": name, "doubleSided": True, "pbrMetallicRoughness": {
                "baseColorFactor": [*(float(c) for c in rgb), float(m.color[3])],
                "metallicFactor": 0.0, "roughnessFactor": float(m.roughness)}}
        if m.color[3] < 1.0:
            material["alphaMode"] = "BLEND"
        if m.unlit:
            material["extensions"] = {"KHR_materials_unlit": {}}
        gltf_materials.append(material)
        prim: dict[str, Any] = {"attributes": attrs, "indices": i_idx, "mode": 4,
                                "material": len(gltf_materials) - 1}
        if targets:
            prim["targets"] = targets
        prims.append(prim)
    return prims, gltf_materials


def _nodes(R: np.ndarray, centre: np.ndarray, turn: tuple[np.ndarray, np.ndarray] | None
           ) -> tuple[list[dict[str, Any]], int]:
    """The facing frame's node (and, with a `turn`, the animated turn about its pivot and
    the mesh shifted back under it); the nodes and the index of the mesh's node."""
    from scipy.spatial.transform import Rotation

    node: dict[str, Any] = {"name": "bemap",
                            "rotation": [float(q) for q in Rotation.from_matrix(R).as_quat()],
                            "translation": [float(t) for t in -(R @ centre)]}
    nodes: list[dict[str, Any]] = [node]
    if turn is None:
        node["mesh"] = 0
        return nodes, 0
    node["children"] = [1]
    nodes.append({"name": "bemap turn", "translation": [float(x) for x in turn[1]],
                  "children": [2]})
    nodes.append({"name": "bemap surface", "mesh": 0,
                  "translation": [float(-x) for x in turn[1]]})
    return nodes, 2


def _animation(buf: GlbBuffer, T: np.ndarray, weights: np.ndarray,
               turn: tuple[np.ndarray, np.ndarray] | None, mesh_node: int) -> dict[str, Any]:
    """The weights track at times `T` (and the turn's rotations, hemisphere-consistent)."""
    from scipy.spatial.transform import Rotation

    Wk = np.ascontiguousarray(weights, dtype=np.float32)
    i_t = buf.scalars(T, bounds=True)
    i_w = buf.scalars(Wk.ravel())
    fps = (len(T) - 1) / float(T[-1] - T[0]) if len(T) > 1 and T[-1] > T[0] else None
    samplers = [{"input": i_t, "output": i_w, "interpolation": "LINEAR"}]
    channels = [{"sampler": 0, "target": {"node": mesh_node, "path": "weights"}}]
    if turn is not None:
        q = Rotation.from_matrix(turn[0]).as_quat().astype(np.float32)
        q[np.flatnonzero(np.cumsum(np.r_[0, np.sign((q[1:] * q[:-1]).sum(1)) < 0]) % 2)] *= -1
        i_q = buf.accessor(np.ascontiguousarray(q).ravel(), None,
                           {"componentType": 5126, "count": len(q), "type": "VEC4"})
        samplers.append({"input": i_t, "output": i_q, "interpolation": "LINEAR"})
        channels.append({"sampler": 1, "target": {"node": 1, "path": "rotation"}})
    return {"name": "morph", "samplers": samplers, "channels": channels,
            "extras": {"frames": len(T), "fps": fps, "seconds": float(T[-1] - T[0])}}
