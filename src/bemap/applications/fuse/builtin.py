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

from bemap._typing import IndexArray
from bemap.mesh.core import TriMesh

__all__ = ["FusionPair", "builtin_pair"]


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
