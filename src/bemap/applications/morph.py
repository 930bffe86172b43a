r"""Morphing through registered surfaces (Section 5.3).

Every surface is registered onto one connectivity (the balanced-map remesh of
the first surface), then each vertex is interpolated in time: the linear
homotopy :math:`H(t) = (1-t) M_0 + t M_1` for two surfaces, a piecewise cubic
Hermite interpolant (SciPy's PCHIP, shape-preserving, no overshoot) through three
or more.
"""

from __future__ import annotations

import contextlib
import copy
import json
import os
import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.applications.register import (
    Landmarks,
    disk_map_passing_warnings,
    pull_back,
    register_landmarks,
)
from bemap.applications.remesh import remesh
from bemap.errors import ResourceLimitError
from bemap.io import atomic_path, write_mesh
from bemap.mesh.core import TriMesh
from bemap.operators.geometry import facing_rotation, vertex_normals
from bemap.parameterization import DiskMap

__all__ = ["MATERIALS", "Morph", "build_morph", "facing_rotation", "interpolate_frames",
           "mouth_opening", "render_mp4", "write_frames", "write_glb"]


@dataclass(frozen=True)
class Morph:
    """Keyframe surfaces sharing one connectivity.

    Attributes
    ----------
    faces : (m, 3) int array
    keyframes : (K, n, 3) float array
        Vertex positions of each registered surface, the first one first.
    times : (K,) float array
        Keyframe times, increasing (default 0, 1, ..., K - 1).
    info : list of dict
        The registration report of each keyframe after the first.
    opening : (j,) int array
        Faces that are the mouth opening, not face surface (see `build_morph`'s
        `mouth`); empty by default.
    """

    faces: IndexArray
    keyframes: FloatArray
    times: FloatArray
    info: list[dict[str, Any]]
    opening: IndexArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    @property
    def surface_faces(self) -> IndexArray:
        """The faces that are surface: all but the `opening`."""
        return np.setdiff1d(np.arange(len(self.faces)), self.opening)


#: how far from the reference's inner-lip contour (fraction of its diagonal) a face may lie,
#: and how much a keyframe must stretch it (longest edge over the median edge), to be cut out
#: as the mouth opening
MOUTH_BAND, MOUTH_STRETCH = 0.02, 4.0


def mouth_opening(faces: IndexArray, keyframes: FloatArray, contour: IndexArray, *,
                  band: float = MOUTH_BAND, stretch: float = MOUTH_STRETCH) -> IndexArray:
    """Faces to cut out as the mouth opening: near the reference's closed lips and torn open.

    A reference face with a closed mouth has no opening: registered onto an open mouth, its
    lips' contact line is stretched across the gap. The faces within `band` (a fraction of
    the bounding-box diagonal) of the closed contour through the reference's inner-lip
    landmarks (`contour`, vertex indices in order around the mouth) whose longest edge, in
    any keyframe, exceeds `stretch` times that keyframe's median edge, are the ones.

    Returns
    -------
    (j,) int array
        Face indices, increasing.
    """
    F = np.asarray(faces, dtype=np.int64)
    K = np.asarray(keyframes, dtype=np.float64)
    X0 = K[0]
    P = X0[np.asarray(contour, dtype=np.int64)]
    a, b = P, np.roll(P, -1, axis=0)
    ab = b - a
    C = X0[F].mean(axis=1)
    t = np.clip(np.einsum("fsd,sd->fs", C[:, None, :] - a[None], ab)
                / np.maximum(np.einsum("sd,sd->s", ab, ab), 1e-300), 0.0, 1.0)
    dist = np.linalg.norm(C[:, None, :] - (a[None] + t[..., None] * ab[None]), axis=2).min(1)
    diag = float(np.linalg.norm(X0.max(0) - X0.min(0)))
    torn = np.zeros(len(F), dtype=bool)
    for X in K:  # over keyframes
        L = np.linalg.norm(X[F[:, [1, 2, 0]]] - X[F], axis=2)
        torn |= L.max(axis=1) > stretch * np.median(L)
    return np.flatnonzero(torn & (dist < band * diag))


def build_morph(meshes: Sequence[TriMesh], landmarks: Sequence[Landmarks], *,
                n_vertices: int | None = None, times: Sequence[float] | None = None,
                mouth: IndexArray | None = None,
                progress: Callable[[str], None] | None = None) -> Morph:
    """Carry one connectivity, the remesh of the first surface, onto every surface.

    Every other surface M_k is registered onto M_0 (`register_landmarks`, sharing
    M_0's balanced disk map g), which gives the disk map h_k of M_k aligned with
    g; each vertex of the remesh sits at a known point of g's disk, and its place
    on M_k is found by point location in h_k's image and barycentric coordinates.

    Parameters
    ----------
    meshes : sequence of TriMesh
        Two or more disks; the first is the reference.
    landmarks : sequence of Landmarks
        ``landmarks[i]`` pairs vertices of ``meshes[i + 1]`` (source) with vertices of
        ``meshes[0]`` (target).
    n_vertices : int, optional
        Vertices of the common remesh over the whole disk (default: the first mesh's).
    times : sequence of float, optional
        Keyframe times (default 0, 1, ...).
    mouth : (c,) int array, optional
        The first surface's inner-lip landmark vertices, in order around the mouth. The
        mouth is then a real opening: the faces `mouth_opening` finds become
        ``Morph.opening``, cut out of the face surface (frame files and the glb's skin
        hold the surface only), so a closed reference is not stretched over an open mouth;
        a video draws them as the dark mouth behind the lips.
    progress : callable, optional
        Called with a line per registered surface.

    Returns
    -------
    Morph
        With ``info[0]["mouth_cut_faces"]`` when `mouth` is given.

    Raises
    ------
    ValueError
        Fewer than two meshes, or not one landmark set per other mesh.
    MeshError, LandmarkError
        From the disk maps and registrations.
    """
    if len(meshes) < 2:
        raise ValueError(f"a morph needs at least two surfaces, got {len(meshes)}")
    if len(landmarks) != len(meshes) - 1:
        raise ValueError(f"expected {len(meshes) - 1} landmark sets (one per surface after the "
                         f"first), got {len(landmarks)}")
    T = np.arange(len(meshes), dtype=np.float64) if times is None else np.asarray(times, float)
    if T.shape != (len(meshes),) or (np.diff(T) <= 0).any():
        raise ValueError("times must be increasing, one per surface")
    g: DiskMap
    g, _ = disk_map_passing_warnings(meshes[0], "reference surface")
    base = remesh(g, n_vertices=n_vertices)
    frames = [np.asarray(base.mesh.vertices)]
    infos = []
    for k, (mesh, lm) in enumerate(zip(meshes[1:], landmarks, strict=True), start=1):
        reg = register_landmarks(mesh, meshes[0], lm, g=g)
        X, _, _ = pull_back(reg.h, mesh.faces, reg.f.boundary, mesh.vertices, base.uv)
        frames.append(X)
        infos.append(reg.info)
        if progress is not None:
            progress(f"registered surface {k} of {len(meshes) - 1}: landmark residual "
                     f"{100 * reg.info['interior_residual_max']:.3f} % of the diagonal, "
                     f"{reg.info['folds']} folds")
    F = np.asarray(base.mesh.faces)
    K = np.stack(frames)
    if mouth is not None:
        # the reference's landmarks sit on its own vertices: their places on the remesh
        # are the remesh vertices nearest them
        from scipy.spatial import cKDTree

        contour = cKDTree(K[0]).query(meshes[0].vertices[np.asarray(mouth, dtype=np.int64)])[1]
        cut = mouth_opening(F, K, contour)
        for info in infos:
            info["mouth_cut_faces"] = int(cut.size)
        if progress is not None:
            progress(f"mouth opening: {cut.size} faces cut along the closed lips")
        return Morph(F, K, T, infos, cut)
    return Morph(F, K, T, infos)


#: the most memory one interpolated frame sequence may take (k frames x n vertices x 3 x 8 B)
MAX_FRAME_BYTES = 4 * 2**30


def interpolate_frames(morph: Morph, t: FloatArray, *, method: str = "auto") -> FloatArray:
    """(len(t), n, 3) in-between surfaces at times `t`.

    ``method``: "linear" (the linear homotopy between consecutive keyframes), "pchip"
    (piecewise cubic Hermite through all keyframes), or "auto" (linear for two
    keyframes, pchip for more).

    Examples
    --------
    >>> m = Morph(np.array([[0, 1, 2]]), np.stack([np.zeros((3, 3)), np.ones((3, 3))]),
    ...           np.array([0.0, 1.0]), [])
    >>> interpolate_frames(m, np.array([0.25]))[0, 0].tolist()
    [0.25, 0.25, 0.25]
    """
    K = len(morph.times)
    k, n = len(np.atleast_1d(t)), morph.keyframes.shape[1]
    need = k * n * 3 * 8
    if need > MAX_FRAME_BYTES:
        raise ResourceLimitError(f"{k} frames of {n} vertices need {need / 2**30:.1f} GiB, over "
                                 f"the {MAX_FRAME_BYTES // 2**30} GiB limit on one frame "
                                 "sequence: ask for fewer frames or vertices")
    if method == "auto":
        method = "linear" if K == 2 else "pchip"
    t = np.clip(np.asarray(t, dtype=np.float64), morph.times[0], morph.times[-1])
    if method == "linear":
        j = np.clip(np.searchsorted(morph.times, t, side="right") - 1, 0, K - 2)
        s = ((t - morph.times[j]) / (morph.times[j + 1] - morph.times[j]))[:, None, None]
        return (1 - s) * morph.keyframes[j] + s * morph.keyframes[j + 1]
    if method == "pchip":
        from scipy.interpolate import PchipInterpolator

        return np.asarray(PchipInterpolator(morph.times, morph.keyframes, axis=0)(t))
    raise ValueError(f"method must be 'auto', 'linear' or 'pchip', got {method!r}")


def write_frames(folder: str | os.PathLike[str], faces: IndexArray, frames: FloatArray, *,
                 stem: str = "frame", suffix: str = ".ply", double: bool = False) -> list[Path]:
    """Write one mesh file per frame (``stem_0000.ply`` ...), each atomically.

    PLY frames are float32 unless `double` (see `bemap.io.write_mesh`).
    """
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, X in enumerate(frames):  # loop over frames, not elements
        p = out / f"{stem}_{i:04d}{suffix}"
        write_mesh(p, TriMesh(X, faces), double=double)
        paths.append(p)
    return paths


#: non-metal PBR materials (glTF ``pbrMetallicRoughness``) of the parts bemap writes
MATERIALS: dict[str, dict[str, Any]] = {
    "skin": {"baseColorFactor": [0.80, 0.62, 0.50, 1.0], "roughnessFactor": 0.55},
    "teeth": {"baseColorFactor": [0.93, 0.90, 0.82, 1.0], "roughnessFactor": 0.35},
    "gums": {"baseColorFactor": [0.45, 0.19, 0.20, 1.0], "roughnessFactor": 0.5},
    "tongue": {"baseColorFactor": [0.60, 0.30, 0.31, 1.0], "roughnessFactor": 0.5},
    "mouth": {"baseColorFactor": [0.15, 0.05, 0.05, 1.0], "roughnessFactor": 0.9},
    "sclera": {"baseColorFactor": [0.95, 0.94, 0.92, 1.0], "roughnessFactor": 0.3},
    "iris": {"baseColorFactor": [0.30, 0.19, 0.11, 1.0], "roughnessFactor": 0.3},
    "pupil": {"baseColorFactor": [0.02, 0.02, 0.02, 1.0], "roughnessFactor": 0.2},
    "lashes": {"baseColorFactor": [0.20, 0.14, 0.11, 0.25], "roughnessFactor": 0.8},
}


def write_glb(path: str | os.PathLike[str], faces: IndexArray, frames: FloatArray,
              times: FloatArray, *, parts: dict[str, IndexArray] | None = None,
              view: FloatArray | None = None) -> None:
    """A glTF 2.0 binary with one morph target per frame and an animation through them.

    The base mesh is frame 0 with per-vertex normals; target i holds frame i minus
    frame 0 in positions and normals (smooth shading in every frame); the animation
    drives the weights with one-hot keys at each frame time, interpolated linearly,
    from 0 to the last time (its frame count and rate in the animation's ``extras``).
    Each part is a primitive with its own non-metal material (`MATERIALS`), all parts
    sharing the vertices; the node turns the surface to face +z with +y up, centred
    at the origin (`facing_rotation`), where viewers put their default camera.

    Parameters
    ----------
    path : str or path
    faces : (m, 3) int array
    frames : (k, n, 3) float array
    times : (k,) float array
        Seconds, increasing.
    parts : dict of str to (m_i,) int arrays, optional
        Face indices per material name (default: every face ``"skin"``).
    view : (3,) float array, optional
        The direction the surface looks (default: frame 0's mean normal).

    Raises
    ------
    ValueError
        A part with an unknown material, or faces in no part.
    """
    F = np.ascontiguousarray(faces, dtype=np.uint32)
    F64 = np.asarray(faces, dtype=np.int64)
    X = np.asarray(frames, dtype=np.float64)
    parts = {"skin": np.arange(len(F))} if parts is None else parts
    unknown = sorted(set(parts) - set(MATERIALS))
    if unknown:
        raise ValueError(f"no material for parts {unknown}; known: {sorted(MATERIALS)}")
    covered = np.zeros(len(F), dtype=bool)
    for idx in parts.values():
        covered[np.asarray(idx, dtype=np.int64)] = True
    if not covered.all():
        raise ValueError(f"{int((~covered).sum())} faces belong to no part")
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
    materials, prims = [], []
    for name, idx in parts.items():
        Fi = F[np.asarray(idx, dtype=np.int64)]
        i_idx = add(Fi.ravel(), 34963, {"componentType": 5125, "count": int(Fi.size),
                                        "type": "SCALAR"})
        m = MATERIALS[name]
        material = {"name": name, "doubleSided": True, "pbrMetallicRoughness": {
            "baseColorFactor": m["baseColorFactor"], "metallicFactor": 0.0,
            "roughnessFactor": m["roughnessFactor"]}}
        if m["baseColorFactor"][3] < 1.0:
            material["alphaMode"] = "BLEND"
        materials.append(material)
        prim: dict[str, Any] = {"attributes": {"POSITION": i_pos, "NORMAL": i_nrm},
                                "indices": i_idx, "mode": 4, "material": len(materials) - 1}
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
        "materials": materials,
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


def render_mp4(path: str | os.PathLike[str], faces: IndexArray, frames: FloatArray, *,
               fps: int = 25, size: tuple[int, int] = (640, 480),
               view: FloatArray | None = None, parts: dict[str, IndexArray] | None = None,
               frame_vertices: IndexArray | None = None, zoom: float = 1.0,
               cull_back: bool = False, multi_samples: int | None = None,
               progress: Callable[[int, int], None] | None = None) -> None:
    """Render frames off screen (lit, smooth-shaded, fixed camera) into an H.264 MP4.

    Parameters
    ----------
    path : str or path
    faces : (m, 3) int array
    frames : (k, n, 3) float array
    fps : int, optional
    size : (int, int), optional
        Width and height in pixels.
    view : (3,) float array, optional
        The direction the surface looks; the camera sits there, +y up (default: the
        first frame's area-weighted mean normal, right for an open face).
    parts : dict of str to (m_i,) int arrays, optional
        Face indices per material of `MATERIALS` (default: every face skin), each drawn
        in its own colour.
    frame_vertices : (j,) int array, optional
        The vertices the camera frames over all frames (default: all).
    zoom : float, optional
        > 1 moves the camera closer.
    cull_back : bool, optional
        Skip faces turned away from the camera (a closed, outward-oriented model such
        as the built-in head: about a third faster in software rendering).
    multi_samples : int, optional
        MSAA samples per pixel (default: pyvista's theme, 8). 1 renders about 30 %
        faster in software (Mesa llvmpipe) at the price of slightly jagged edges.
    progress : callable, optional
        Called with (frames done, frames).

    Raises
    ------
    ImportError
        If pyvista or imageio-ffmpeg is missing (``pip install 'bemap[morph]'``).
    """
    try:
        import imageio_ffmpeg
        import pyvista as pv
    except ImportError as exc:
        raise ImportError("rendering needs pyvista and imageio-ffmpeg: "
                          "pip install 'bemap[morph]'") from exc
    pv.OFF_SCREEN = True
    with contextlib.suppress(Exception):  # VTK's "bad X server connection" chatter on stderr
        import vtk

        vtk.vtkObject.GlobalWarningDisplayOff()
    F = np.asarray(faces, dtype=np.int64)
    parts = {"skin": np.arange(len(F))} if parts is None else parts
    theme = copy.deepcopy(pv.global_theme)
    if multi_samples is not None:
        theme.multi_samples = multi_samples
    plotter = pv.Plotter(off_screen=True, window_size=list(size), theme=theme)
    plotter.set_background("white")  # type: ignore[arg-type]
    surfaces = []   # one surface per part, on its own vertices: (surface, vertices, faces)
    for name, idx in parts.items():
        Fi = F[np.asarray(idx, dtype=np.int64)]
        vi = np.unique(Fi)
        local = np.searchsorted(vi, Fi)
        cells = np.hstack([np.full((len(local), 1), 3), local]).astype(np.int64).ravel()
        surf = pv.PolyData(np.asarray(frames[0][vi], dtype=np.float64), cells)
        surf.point_data.set_array(vertex_normals(frames[0][vi], local), "Normals")
        surf.point_data.active_normals_name = "Normals"   # VTK uses ours, computes none
        rgb = MATERIALS[name]["baseColorFactor"][:3]
        rough = MATERIALS[name]["roughnessFactor"]
        plotter.add_mesh(surf, color=rgb, smooth_shading=True, specular=0.5 * (1.0 - rough),
                         specular_power=20.0, culling="back" if cull_back else None,
                         opacity=float(MATERIALS[name]["baseColorFactor"][3]))
        # a part that never moves (the eyeballs while the mouth speaks) is uploaded once
        moves = bool(np.ptp(frames[:, vi], axis=0).max() > 0) if len(frames) > 1 else False
        if moves:
            surfaces.append((surf, vi, local))
    used = np.unique(F) if frame_vertices is None else np.asarray(frame_vertices, dtype=np.int64)
    lo, hi = frames[:, used].min(axis=(0, 1)), frames[:, used].max(axis=(0, 1))
    centre = (lo + hi) / 2
    # fixed camera on the view direction, framing the chosen faces in all frames
    R = facing_rotation(frames[0], F, view=view)
    dist = 1.7 * float(np.linalg.norm(hi - lo)) / zoom
    plotter.camera_position = [tuple(centre + dist * R[2]), tuple(centre), tuple(R[1])]
    w, h = size
    with atomic_path(path) as tmp:
        # the index (moov) first: players start before the whole file has arrived
        writer = imageio_ffmpeg.write_frames(os.fspath(tmp), (w, h), fps=fps, codec="libx264",
                                             pix_fmt_out="yuv420p", macro_block_size=8,
                                             quality=7,
                                             output_params=["-y", "-preset", "veryfast",
                                                            "-movflags", "+faststart"])
        writer.send(None)
        try:
            for i, X in enumerate(frames):  # loop over frames
                for surf, vi, local in surfaces:   # in place: the GPU buffers are reused
                    P = np.asarray(X[vi], dtype=np.float64)
                    surf.points[:] = P  # type: ignore[index]
                    surf.point_data["Normals"][:] = vertex_normals(P, local)  # type: ignore[index]
                    surf.Modified()
                plotter.render()
                img = np.asarray(plotter.screenshot(return_img=True))
                writer.send(np.ascontiguousarray(img[:h, :w, :3]))
                if progress is not None:
                    progress(i + 1, len(frames))
        finally:
            writer.close()
            plotter.close()
