"""The built-in fusion pair: bemap's head and a face of another identity, both ICT FaceKit.

The head is the built-in talking head's skin (`load_talking_head`); the face is the
FaceKit's face part with another identity (``bemap/data/ict_fusion_face.npz``, made by
``tools/make_fusion_face.py``): a believable person fused into a believable head, from the
permissive data bemap ships. Both carry the 68 Multi-PIE landmarks, paired in order.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from importlib import resources

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.mesh.core import TriMesh

__all__ = ["FusionPair", "HeadEyes", "builtin_eyes", "builtin_pair", "follow_eyes"]


@dataclass(frozen=True)
class FusionPair:
    """A head, a face and their landmarks (vertex indices, paired in order).

    Attributes
    ----------
    head : TriMesh
        Manifold, with holes (neck, eyes, mouth).
    face : TriMesh
        The face with its eye and mouth holes filled (`bemap.mesh.fill_holes`) and the
        few ear triangles of its rim removed (`bemap.mesh.remove_ears`): a disk.
    head_landmarks, face_landmarks : (68,) int arrays
    """

    head: TriMesh
    face: TriMesh
    head_landmarks: IndexArray
    face_landmarks: IndexArray


@functools.lru_cache(maxsize=1)
def builtin_pair() -> FusionPair:
    """The built-in pair, read once per process.

    Examples
    --------
    >>> p = builtin_pair()
    >>> p.head_landmarks.shape, p.face_landmarks.shape, p.face.euler_characteristic
    ((68,), (68,), 1)
    """
    from bemap.applications.broadcast.head import load_talking_head
    from bemap.mesh.fill import fill_holes
    from bemap.mesh.repair import remove_ears, remove_unreferenced

    th = load_talking_head()
    head = remove_unreferenced(TriMesh(th.vertices, th.faces[th.skin_faces]))
    head_lm = np.searchsorted(head.kept_vertices, th.landmarks)
    with resources.files("bemap.data").joinpath("ict_fusion_face.npz").open("rb") as fh:
        d = np.load(fh, allow_pickle=False)
        face = TriMesh(d["vertices"].astype(np.float64), d["faces"].astype(np.int64))
        face_lm = d["landmarks68"].astype(np.int64)
    # the FaceKit face's rim has a few ear triangles (a tip with no interior neighbour)
    trimmed = remove_ears(fill_holes(face).mesh)
    face_lm = np.searchsorted(trimmed.kept_vertices, face_lm)
    return FusionPair(head.mesh, trimmed.mesh, head_lm, face_lm)


@dataclass(frozen=True)
class HeadEyes:
    """The built-in head's eyeballs, to draw in its eye holes (a head's skin has none).

    Attributes
    ----------
    vertices : (p, 3) float array
    faces : (q, 3) int array
    colors : (p, 3) float array
        Display colours: sclera, iris with its darker rim, pupil
        (`bemap.applications.broadcast.head.TalkingHead.eye_colors`).
    eyes : tuple of two (p_i,) int arrays
        Each eyeball's vertices (into `vertices`).
    landmarks : tuple of two (6,) int arrays
        The head's landmark vertices around each of them (Multi-PIE 36-41 and 42-47,
        into `builtin_pair`'s head).
    """

    vertices: FloatArray
    faces: IndexArray
    colors: FloatArray
    eyes: tuple[IndexArray, IndexArray]
    landmarks: tuple[IndexArray, IndexArray]


@functools.lru_cache(maxsize=1)
def builtin_eyes() -> HeadEyes:
    """The built-in head's eyeballs, each with the head landmarks around it.

    Examples
    --------
    >>> e = builtin_eyes()
    >>> [len(lm) for lm in e.landmarks], e.colors.shape == e.vertices.shape
    ([6, 6], True)
    """
    from bemap.applications.broadcast.head import load_talking_head
    from bemap.applications.palette import MATERIALS

    th = load_talking_head()
    faces = np.concatenate([th.faces[th.parts[p]] for p in ("sclera", "iris", "pupil")])
    used = np.unique(faces)
    local = np.searchsorted(used, faces)
    pair = builtin_pair()
    groups = [pair.head_landmarks[36:42], pair.head_landmarks[42:48]]
    eyes = []
    for ball in th.eyeballs:   # each eyeball with the eye whose landmarks are nearest
        eyes.append(np.searchsorted(used, np.intersect1d(ball, used)))
    centre = [th.vertices[used[e]].mean(axis=0) for e in eyes]
    near = [int(np.argmin([np.linalg.norm(pair.head.vertices[g].mean(axis=0) - c)
                           for c in centre])) for g in groups]
    return HeadEyes(th.vertices[used], local, th.eye_colors(MATERIALS)[used],
                    (eyes[near[0]], eyes[near[1]]), (groups[0], groups[1]))


def follow_eyes(eyes: HeadEyes, before: FloatArray, after: FloatArray) -> FloatArray:
    """(p, 3) the eyeballs moved with the fused head: each by the mean move of the head's
    landmarks around it, from `before` (the head's vertices) to `after` (the fused head's)."""
    out = np.array(eyes.vertices, dtype=np.float64)
    for ball, lm in zip(eyes.eyes, eyes.landmarks, strict=True):
        out[ball] += (np.asarray(after)[lm] - np.asarray(before)[lm]).mean(axis=0)
    return out
