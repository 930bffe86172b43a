"""Steps 3 and 4 of the fusion: the face region registered onto the face, then blended."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.applications.fuse.align import Similarity, _check_indices, similarity_transform
from bemap.applications.fuse.deform import DEFAULT_LAMBDA2, Deformation, LandmarkDeformer
from bemap.applications.fuse.region import (
    FaceRegion,
    blend_weights,
    face_margin,
    face_region,
    mouth_weights,
)
from bemap.applications.register import Landmarks, Registration, register_landmarks
from bemap.errors import LandmarkError
from bemap.mesh.checks import require_disk, require_manifold
from bemap.mesh.core import TriMesh
from bemap.operators.geometry import face_normals

__all__ = ["Fusion", "fuse", "fuse_frames", "seam_report"]


@dataclass(frozen=True)
class Fusion:
    """A face fused into a head.

    Attributes
    ----------
    mesh : TriMesh
        The fused head: the head's faces and vertex order.
    deformed : (n, 3) float array
        The head after alignment (5.4), before the blend.
    region : FaceRegion
    weights : (k,) float array
        w on S's vertices.
    transform : Similarity
        Carries the face's coordinates into the head's.
    face : TriMesh
        The face after that transform.
    registration : Registration
        f: S (filled) -> the aligned face.
    head_landmarks, face_landmarks : (k,) int arrays
        The pairs used.
    report : dict
        Seam gap, normal jump, landmark residuals and folds (see `fuse`).
    lam2, iterations, backend : float, int, str
        The settings of (5.4), reused by `fuse_frames`.
    """

    mesh: TriMesh
    deformed: FloatArray
    region: FaceRegion
    weights: FloatArray
    transform: Similarity
    face: TriMesh
    registration: Registration
    head_landmarks: IndexArray
    face_landmarks: IndexArray
    report: dict[str, Any] = field(default_factory=dict)
    lam2: float = DEFAULT_LAMBDA2
    iterations: int = 30
    backend: str = "auto"


def seam_report(head: TriMesh, before: FloatArray, after: FloatArray, region: FaceRegion
                ) -> dict[str, float]:
    """Where the fused face meets the head: gaps and normal jumps.

    ``seam_gap``: the largest distance a seam vertex moved (the blend keeps it).
    ``seam_ring_step``: the largest move of the first ring of S's vertices inside the
    seam, the step the face makes where it leaves the head. ``normal_jump_deg``: the
    largest angle between the normals of the two faces across a seam edge, after the
    blend (``normal_jump_before_deg`` on the head alone). Lengths are fractions of the
    head's bounding-box diagonal.
    """
    diag = float(np.linalg.norm(before.max(0) - before.min(0)))
    seam = region.vertices[region.seam]
    gap = float(np.linalg.norm(after[seam] - before[seam], axis=1).max())
    on = np.zeros(head.n_vertices, dtype=bool)
    on[seam] = True
    inS = np.zeros(head.n_vertices, dtype=bool)
    inS[region.vertices] = True
    E = head.edges
    touch = on[E[:, 0]] ^ on[E[:, 1]]
    ring = np.unique(np.where(on[E[touch, 0]], E[touch, 1], E[touch, 0]))
    ring = ring[inS[ring]]
    step = float(np.linalg.norm(after[ring] - before[ring], axis=1).max()) if ring.size else 0.0
    # seam edges: both ends on the seam, one face in S and one outside
    face_in = np.zeros(head.n_faces, dtype=bool)
    face_in[region.faces] = True
    he_edge = head.halfedge_edges
    he_face = np.repeat(np.arange(head.n_faces), 3)
    seam_edge = on[E[:, 0]] & on[E[:, 1]]
    sel = seam_edge[he_edge]
    inner = np.full(len(E), -1)
    outer = np.full(len(E), -1)
    inner[he_edge[sel & face_in[he_face]]] = he_face[sel & face_in[he_face]]
    outer[he_edge[sel & ~face_in[he_face]]] = he_face[sel & ~face_in[he_face]]
    both = (inner >= 0) & (outer >= 0)

    def jump(V: FloatArray) -> float:
        if not both.any():
            return 0.0
        N = face_normals(V, head.faces)
        c = np.clip((N[inner[both]] * N[outer[both]]).sum(1), -1.0, 1.0)
        return float(np.degrees(np.arccos(c)).max())

    return {"seam_gap": gap / diag, "seam_ring_step": step / diag,
            "normal_jump_deg": jump(after), "normal_jump_before_deg": jump(before),
            "seam_vertices": int(seam.size), "head_diagonal": diag}


def fuse(head: TriMesh, face: TriMesh, head_landmarks: IndexArray, face_landmarks: IndexArray,
         *, lam2: float = DEFAULT_LAMBDA2, iterations: int = 30, margin: float | None = None,
         region_vertices: IndexArray | None = None, backend: str = "auto",
         progress: Callable[[str], None] | None = None) -> Fusion:
    """Fuse a scanned face into a head model (Section 5.4).

    Parameters
    ----------
    head : TriMesh
        A manifold, connected head (holes allowed: neck, eyes, mouth).
    face : TriMesh
        A disk: the scanned face.
    head_landmarks, face_landmarks : (k,) int arrays
        Corresponding landmark vertices, in the same order.
    lam2 : float, optional
        lambda^2 of (5.4) (the paper: 0.03).
    iterations : int, optional
        At most this many steps of (5.4).
    margin : float, optional
        The face region's geodesic margin in head units (see `face_region`).
    region_vertices : (j,) int array, optional
        The face region's head vertices, instead of the landmark outline.
    backend : str, optional
        Sparse backend.
    progress : callable, optional
        Called with one line per stage.

    Returns
    -------
    Fusion
        With ``report``: ``seam_gap``, ``seam_ring_step``, ``normal_jump_deg``,
        ``normal_jump_before_deg`` (see `seam_report`), ``alignment_rms`` (landmarks
        after the similarity), ``deformation_residual_max``, ``landmark_residual_max``
        and ``_mean`` (fused head landmarks to the face's, fractions of the head
        diagonal), ``registration_folds`` (in the disk), ``flipped_faces`` (faces of
        S whose normal turned more than 90 degrees), ``region_vertices``, ``margin``.

    Raises
    ------
    MeshError
        A head that is not manifold, a face that is not a disk.
    LandmarkError
        Bad landmarks.
    TopologyError
        A face region that is not a disk.

    Examples
    --------
    >>> from bemap.applications.broadcast.faces import face_surface, head_surface
    >>> h, f = head_surface(points=1500), face_surface(rings=10)
    >>> fu = fuse(h.mesh, f.mesh, h.landmarks, f.landmarks)
    >>> fu.mesh.n_vertices == h.mesh.n_vertices, fu.report["seam_gap"]
    (True, 0.0)
    """
    say = progress or (lambda s: None)
    require_manifold(head)
    require_disk(face)
    P = _check_indices(head_landmarks, head.vertices, "head landmarks")
    Q = _check_indices(face_landmarks, face.vertices, "face landmarks")
    if P.size != Q.size:
        raise LandmarkError(f"expected as many head landmarks as face landmarks, got {P.size} "
                            f"and {Q.size}")
    T = similarity_transform(face.vertices[Q], head.vertices[P])
    aligned = TriMesh(T.apply(face.vertices), face.faces)
    diag = float(np.linalg.norm(head.vertices.max(0) - head.vertices.min(0)))
    q = aligned.vertices[Q]
    rms = float(np.sqrt(((q - head.vertices[P]) ** 2).sum(1).mean()))
    say(f"aligned: scale {T.scale:.4g}, landmark RMS {100 * rms / diag:.2f} % of the head diagonal")
    deformer = LandmarkDeformer(head, P, lam2=lam2, backend=backend)
    deformation = deformer.deform(q, iterations=iterations)
    deformed = TriMesh(deformation.vertices, head.faces)
    say(f"deformed (5.4) in {deformation.iterations} steps: landmark residual "
        f"{100 * deformation.residuals[-1] / diag:.3f} %")
    if margin is None and region_vertices is None:
        margin = face_margin(aligned, Q)
    region = face_region(deformed, P, margin=margin, vertices=region_vertices)
    pos = np.full(head.n_vertices, -1, dtype=np.int64)
    pos[region.vertices] = np.arange(region.vertices.size)
    if (pos[P] < 0).any():
        raise LandmarkError("some head landmarks lie outside the face region; give a region that "
                            "contains them")
    w = blend_weights(region)
    say(f"face region: {region.vertices.size} vertices, {region.seam.size} on the seam")
    reg = register_landmarks(region.filled.mesh, aligned, Landmarks(pos[P], Q), backend=backend)
    say(f"registered onto the face: {reg.info['folds']} folds")
    k = region.mesh.n_vertices
    fv = reg.mesh.vertices[:k]
    V = deformation.vertices.copy()
    S = region.vertices
    V[S] = w[:, None] * V[S] + (1.0 - w[:, None]) * fv
    fused = TriMesh(V, head.faces)
    report = _report(head, deformation, fused, region, P, q, rms, diag, reg)
    return Fusion(fused, deformation.vertices, region, w, T, aligned, reg, P, Q, report,
                  lam2, iterations, backend)


def _report(head: TriMesh, deformation: Deformation, fused: TriMesh, region: FaceRegion,
            P: IndexArray, q: FloatArray, rms: float, diag: float,
            reg: Registration) -> dict[str, Any]:
    V0 = deformation.vertices
    Fs = head.faces[region.faces]
    flip = int(((face_normals(fused.vertices, Fs) * face_normals(V0, Fs)).sum(1) < 0).sum())
    res = np.linalg.norm(fused.vertices[P] - q, axis=1) / diag
    return {
        **seam_report(head, V0, fused.vertices, region),
        "alignment_rms": rms / diag,
        "deformation_iterations": deformation.iterations,
        "deformation_residual_max": deformation.residuals[-1] / diag,
        "landmark_residual_max": float(res.max()), "landmark_residual_mean": float(res.mean()),
        "registration_folds": int(reg.info["folds"]), "flipped_faces": flip,
        "region_vertices": int(region.vertices.size), "region_faces": int(region.faces.size),
        "margin": region.margin,
    }


def fuse_frames(fusion: Fusion, frames: FloatArray, *, redeform: bool = True,
                landmark_motion: FloatArray | None = None) -> FloatArray:
    """(t, n, 3) heads: each frame of the face fused into the head as `fusion` was.

    Every frame must have the fused face's connectivity (a morph or broadcast
    sequence on one mesh). The alignment, face region, weights and registration
    are reused. With `redeform`, S is also bent (5.4) by each frame's landmark
    motion relative to the fused face, with its seam held fixed (one factorization
    for all frames): a jaw that opens moves the head's chin inside S, the mouth's
    motion is not damped by the weights, and nothing outside S moves. Around the head's
    own mouth opening (`mouth_weights`) the fused face is moved by that bending of S with
    the mouth open, not placed on the frame's face: a face scanned with closed lips
    stretches its lip line across every opening, and the head's lips, registered onto
    that line, tore along it.

    `landmark_motion` (t, q, 3), in the frames' coordinates, is each frame's move of the
    face landmarks from the fused face, where the frames' own landmark vertices do not
    follow them (a registration that left a lip landmark on the other lip); by default
    it is the frames' landmark vertices' move.

    Raises
    ------
    ValueError
        Frames of another vertex count, or landmark motion of another shape.
    """
    Fr = np.asarray(frames, dtype=np.float64)
    if Fr.ndim != 3 or Fr.shape[1:] != (fusion.face.n_vertices, 3):
        raise ValueError(f"expected frames of shape (t, {fusion.face.n_vertices}, 3), got "
                         f"{Fr.shape}")
    q = fusion.face_landmarks.size
    if landmark_motion is not None and np.shape(landmark_motion) != (len(Fr), q, 3):
        raise ValueError(f"expected landmark motion of shape ({len(Fr)}, {q}, 3), got "
                         f"{np.shape(landmark_motion)}")
    region = fusion.region
    k = region.mesh.n_vertices
    tri = fusion.registration.target_faces[:k]
    bary = fusion.registration.barycentric[:k]
    corners = fusion.face.faces[tri]                                 # (k, 3)
    S = region.vertices
    w = fusion.weights[:, None]
    pos = np.full(fusion.mesh.n_vertices, -1, dtype=np.int64)
    pos[S] = np.arange(k)
    PS = pos[fusion.head_landmarks]
    deformer = None
    if redeform:
        filled = region.filled.mesh
        base = filled.vertices.copy()
        base[:k] = fusion.deformed[S]
        deformer = LandmarkDeformer(TriMesh(base, filled.faces), PS, lam2=fusion.lam2,
                                    fixed=region.seam, backend=fusion.backend)
    q0 = fusion.face.vertices[fusion.face_landmarks]
    out = np.broadcast_to(fusion.deformed, (len(Fr), *fusion.deformed.shape)).copy()
    T = fusion.transform
    if landmark_motion is None:
        moves = np.stack([T.apply(f[fusion.face_landmarks]) for f in Fr]) - q0 if len(Fr) \
            else np.zeros((0, q, 3))
    else:   # displacements: the similarity's rotation and scale alone
        d = np.asarray(landmark_motion, dtype=np.float64)
        moves = T.apply(d.reshape(-1, 3)).reshape(d.shape) - T.apply(np.zeros((1, 3)))
    mouth = None
    if redeform and len(Fr):
        # the head's own mouth follows the landmarks, not the face's surface: a face scanned
        # with closed lips stretches its lip line across every opening, and the head's
        # upper and lower lip rims, registered onto that line, would tear along it
        motion = np.linalg.norm(moves, axis=2).max(axis=0)
        if motion.max() > 0:
            mouth = mouth_weights(region, fusion.deformed[S], int(PS[np.argmax(motion)]))
        if mouth is not None:   # on S itself, mouth open: the lips meet only at the corners
            lips = LandmarkDeformer(TriMesh(fusion.deformed[S], region.mesh.faces), PS,
                                    lam2=fusion.lam2, fixed=region.seam, backend=fusion.backend)
    fused = fusion.mesh.vertices[S]
    for i in range(len(Fr)):  # over frames
        X = T.apply(Fr[i])
        VS = fusion.deformed[S]
        moved = moves[i]
        if deformer is not None:
            if np.abs(moved).max() > 0:
                VS = deformer.deform(fusion.deformed[fusion.head_landmarks] + moved,
                                     iterations=fusion.iterations).vertices[:k]
        out[i, S] = w * VS + (1.0 - w) * np.einsum("kc,kcd->kd", bary, X[corners])
        if mouth is not None and np.abs(moved).max() > 0:
            # the fused face moved as the landmarks move the head's own mouth
            VM = lips.deform(fusion.deformed[fusion.head_landmarks] + moved,
                             iterations=fusion.iterations).vertices
            m = mouth[:, None]
            out[i, S] = (1.0 - m) * out[i, S] + m * (fused + VM - fusion.deformed[S])
    return out
