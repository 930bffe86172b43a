r"""Morphing through registered surfaces (Section 5.3).

Every surface is registered onto one connectivity (the balanced-map remesh of
the first surface), then each vertex is interpolated in time: the linear
homotopy :math:`H(t) = (1-t) M_0 + t M_1` for two surfaces, a piecewise cubic
Hermite interpolant (SciPy's PCHIP, shape-preserving, no overshoot) through three
or more. The frames are written by `write_frames` (one mesh per frame),
`bemap.io.write_glb` (one animated glTF) and `bemap.viz.render_mp4` (a video).
"""

from __future__ import annotations

import os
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
from bemap.io import write_mesh
from bemap.mesh.core import TriMesh
from bemap.parameterization import DiskMap

__all__ = ["Morph", "build_morph", "interpolate_frames", "mouth_opening", "write_frames"]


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
