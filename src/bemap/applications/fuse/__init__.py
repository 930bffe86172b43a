r"""Head-face alignment and fusion (Section 5.4).

A scanned face N is fused into a head model M in four steps:

1. **alignment**: the similarity (scale, rotation, translation) that best carries
   N's landmarks onto M's (Umeyama's least-squares solution), applied to N;
2. **deformation** (5.4): the head is bent towards the face's landmarks,

   .. math:: V^{(k+1)} = \arg\min_V \|L_D (V - V^{(k)})\|^2
             + \lambda^2 \sum_\ell \|v_{P(\ell)} - q_\ell\|^2,

   with L_D the head's cotangent Laplacian, factored once;
3. **registration** f: S -> N of the face region S of the head onto the scan,
   through balanced disk maps and the landmarks (Section 5.2);
4. **blend**: :math:`v \leftarrow w v + (1 - w) f(v)` on S with
   :math:`w = 1 - (d(v, \partial S) / \max d)^2` and d a geodesic distance on S
   (fast marching, potpourri3d).

The fused head keeps the head's vertices, faces and their order. The face region
S is the part of the head inside a closed curve around the landmarks (shortest
edge paths between the landmarks of their convex outline), grown by a geodesic
margin, or a vertex set the user gives. The head's own holes inside S (eyes,
mouth) are filled for the disk maps only.
"""

from __future__ import annotations

from bemap.applications.fuse.align import Similarity, pair_landmarks, similarity_transform
from bemap.applications.fuse.builtin import (
    FusionPair,
    HeadEyes,
    builtin_eyes,
    builtin_pair,
    follow_eyes,
)
from bemap.applications.fuse.deform import (
    DEFAULT_LAMBDA2,
    Deformation,
    LandmarkDeformer,
    deform_to_landmarks,
)
from bemap.applications.fuse.fusion import Fusion, fuse, fuse_frames, seam_report
from bemap.applications.fuse.region import (
    FaceRegion,
    blend_weights,
    face_direction,
    face_margin,
    face_region,
)

__all__ = [
    "DEFAULT_LAMBDA2",
    "Deformation",
    "FaceRegion",
    "Fusion",
    "FusionPair",
    "HeadEyes",
    "LandmarkDeformer",
    "Similarity",
    "blend_weights",
    "builtin_eyes",
    "builtin_pair",
    "deform_to_landmarks",
    "face_direction",
    "face_margin",
    "face_region",
    "follow_eyes",
    "fuse",
    "fuse_frames",
    "pair_landmarks",
    "seam_report",
    "similarity_transform",
]
