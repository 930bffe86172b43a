"""Make bemap's built-in talking head, ``src/bemap/data/ict_talking_head.npz``, from the ICT
FaceKit model (MIT, (c) 2020 USC Institute for Creative Technologies).

Usage: python tools/make_talking_head.py [ICT_FACEKIT.npz]
(default: ../shared/meshes/ict_facekit/ict_facekit.npz beside the checkout)

Kept: the skin (face, head and neck), the mouth socket, gums and tongue, teeth, the eye
sockets, the eyeballs and the eyelashes; the transparent eye layers (lacrimal fluid, blend,
occlusion) are dropped. Each eyeball is two spheres (the FaceKit README's "sclera" and
"iris" vertex ranges); the outer one is the clear cornea and is dropped, the inner one gets
its colours from the angle to the gaze (+z): pupil within 11 degrees, iris within 30, sclera
beyond (the FaceKit paints them with a texture). The tongue and the throat (the mouth
socket's back half) get materials of their own, by place (`_split_mouth`); the lips a
per-vertex weight of their colour, smooth across their border (`_lip_weight`).
Vertices keep their FaceKit order, renumbered over the kept ones; positions in metres.
Kept blendshapes: the mouth, jaw and blink ones the viseme table uses, and the brow and
eye-look ones of the idle motion, as float16 offsets (at most 0.05 mm of rounding on offsets
of up to 4.2 cm). The eyeballs' vertex ranges are stored too (``eyeball_left`` and
``eyeball_right``, renumbered): the gaze turns them. One shape is our own, ``tongueUp``
(`_tongue_up`): the FaceKit's tongue does not move but with the jaw.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "src" / "bemap" / "data" / "ict_talking_head.npz"

#: FaceKit part -> bemap material (bemap.applications.palette.MATERIALS)
PARTS = {"face": "skin", "head_and_neck": "skin", "mouth_socket": "mouth",
         "eye_socket_left": "skin", "eye_socket_right": "skin", "gums_and_tongue": "gums",
         "teeth": "teeth", "eyeball_left": "sclera", "eyeball_right": "sclera",
         "eyelashes_left": "lashes", "eyelashes_right": "lashes"}
CORNEA = [(21451, 22220), (23021, 23790)]      # inclusive FaceKit vertex ranges ("sclera")
INNER = [(22221, 23020), (23791, 24590)]       # the inner eyeball spheres ("iris")
PUPIL_DEG, IRIS_DEG = 11.0, 30.0
SHAPES = ["jawOpen", "mouthClose", "mouthFunnel", "mouthPucker", "mouthStretch_L",
          "mouthStretch_R", "mouthSmile_L", "mouthSmile_R", "mouthRollLower", "mouthRollUpper",
          "mouthPress_L", "mouthPress_R", "mouthLowerDown_L", "mouthLowerDown_R",
          "mouthUpperUp_L", "mouthUpperUp_R", "mouthShrugLower", "mouthShrugUpper",
          "eyeBlink_L", "eyeBlink_R",
          # idle life: the brows with the speech, the lids following the gaze
          "browInnerUp_L", "browInnerUp_R", "browOuterUp_L", "browOuterUp_R", "browDown_L",
          "browDown_R", "eyeLookUp_L", "eyeLookUp_R", "eyeLookDown_L", "eyeLookDown_R",
          "eyeLookIn_L", "eyeLookIn_R", "eyeLookOut_L", "eyeLookOut_R"]


def main() -> int:
    src = Path(sys.argv[1]) if len(sys.argv) > 1 else \
        ROOT.parent / "shared" / "meshes" / "ict_facekit" / "ict_facekit.npz"
    d = np.load(src, allow_pickle=False)
    names = [str(n) for n in d["part_names"]]
    F, fp = d["faces"].astype(np.int64), d["face_part"]
    V0 = d["vertices"].astype(np.float64)
    cornea = np.zeros(len(V0), dtype=bool)
    for a, b in CORNEA:
        cornea[a:b + 1] = True
    keep = np.isin(fp, [names.index(p) for p in PARTS]) & ~cornea[F].all(axis=1)
    used = np.unique(F[keep])
    new = np.full(len(d["vertices"]), -1, dtype=np.int64)
    new[used] = np.arange(used.size)
    faces = new[F[keep]]
    materials = sorted(set(PARTS.values()) | {"iris", "pupil", "tongue", "throat"})
    mat = np.array([materials.index(PARTS[names[i]]) for i in fp[keep]], dtype=np.int8)
    Fk = F[keep]
    for a, b in INNER:
        on = (Fk >= a).all(axis=1) & (Fk <= b).all(axis=1)
        centre = V0[a:b + 1].mean(axis=0)
        d_ = V0[Fk[on]].mean(axis=1) - centre
        angle = np.degrees(np.arccos(np.clip(d_[:, 2] / np.linalg.norm(d_, axis=1), -1, 1)))
        sel = np.flatnonzero(on)
        mat[sel[angle < IRIS_DEG]] = materials.index("iris")
        mat[sel[angle < PUPIL_DEG]] = materials.index("pupil")
    expr = [str(n) for n in d["expression_names"]]
    offsets = np.stack([d["expression_offsets"][expr.index(s)][used] for s in SHAPES]) * 0.01
    lm_file = ROOT.parent / "shared" / "meshes" / "faces_ict" / "ict_landmarks_multipie68.json"
    landmarks = new[np.array(json.loads(lm_file.read_text())["multipie68"], dtype=np.int64)]
    lm68 = np.array(json.loads(lm_file.read_text())["multipie68"], dtype=np.int64)
    _split_mouth(mat, materials, V0[Fk].mean(axis=1) * 0.01)
    tongue_v = np.unique(faces[mat == materials.index("tongue")])
    offsets = np.concatenate([offsets, _tongue_up(V0[used] * 0.01, tongue_v)[None]])
    face_v = np.zeros(len(V0), dtype=bool)
    face_v[F[fp == names.index("face")].ravel()] = True
    lip_weight = _lip_weight(V0[used] * 0.01, V0[lm68] * 0.01, face_v[used])
    skin = np.isin(fp[keep], [names.index("face"), names.index("head_and_neck")])
    face_only = fp[keep] == names.index("face")
    np.savez_compressed(
        OUT, vertices=(d["vertices"][used] * 0.01).astype(np.float32),
        faces=faces.astype(np.int32), face_material=mat, materials=np.array(materials),
        shape_names=np.array([*SHAPES, "tongueUp"]), shape_offsets=offsets.astype(np.float16),
        landmarks68=landmarks.astype(np.int32), face_region=face_only, skin=skin,
        lip_weight=lip_weight.astype(np.float16),
        eyeball_left=_eyeball(d, names, used, new, "eyeball_left"),
        eyeball_right=_eyeball(d, names, used, new, "eyeball_right"),
        source=np.array("ICT FaceKit @da5f95a (github ICT-VGL/ICT-FaceKit), MIT, (c) 2020 USC "
                        "Institute for Creative Technologies; made by tools/make_talking_head.py"))
    err = np.abs(offsets.astype(np.float16).astype(np.float64) - offsets).max()
    print(f"{OUT}: {used.size} vertices, {len(faces)} faces, {len(offsets)} shapes, "
          f"{OUT.stat().st_size / 1e6:.2f} MB, float16 rounding <= {err * 1000:.3f} mm")
    return 0


#: the tongue tip's lift and its push forward in "tongueUp" (metres), and where along the
#: tongue (z, from its back) the lift starts: the tip reaches the alveolar ridge at the
#: alveolar viseme's weight and jaw opening
TONGUE_LIFT, TONGUE_FORWARD, TONGUE_BEND = 0.019, 0.003, 0.045


def _tongue_up(V: np.ndarray, tongue: np.ndarray) -> np.ndarray:
    """(n, 3) a shape of our own the FaceKit lacks: the tongue's front raised towards the
    alveolar ridge (ㄉㄊㄋㄌ), smoothly from nothing at TONGUE_BEND behind its tip."""
    out = np.zeros_like(V)
    z = V[tongue, 2]
    f = np.clip((z - (z.max() - TONGUE_BEND)) / TONGUE_BEND, 0.0, 1.0)
    s = f * f * (3.0 - 2.0 * f)
    out[tongue, 1] = TONGUE_LIFT * s
    out[tongue, 2] = TONGUE_FORWARD * s
    return out


def _split_mouth(mat: np.ndarray, materials: list[str], centres: np.ndarray) -> None:
    """Give the tongue and the throat their own materials, by place (metres).

    The tongue: the gums-and-tongue faces between the lower teeth (|x| < 24 mm), below
    the bite and behind the front teeth. The throat: the mouth socket's back half
    (z < 6 cm), darker, so the mouth has depth.
    """
    C = centres
    tongue = (mat == materials.index("gums")) & (np.abs(C[:, 0]) < 0.024) \
        & (C[:, 1] < -0.028) & (C[:, 2] > 0.02) & (C[:, 2] < 0.095)
    throat = (mat == materials.index("mouth")) & (C[:, 2] < 0.06)
    mat[tongue] = materials.index("tongue")
    mat[throat] = materials.index("throat")


def _lip_weight(V: np.ndarray, landmarks: np.ndarray, face_vertices: np.ndarray) -> np.ndarray:
    """(n,) how much of the lips' colour each vertex takes (metres): 1 inside the outer lip
    contour (Multi-PIE 48-59) seen from the front, 0 outside, a smoothstep over 1.5 mm
    either side of it, so the lips' border is smooth whatever the triangles."""
    from matplotlib.path import Path as MPath

    outer = landmarks[48:60]
    ring = np.vstack([outer, outer[:1]])[:, :2]
    P = V[:, :2]
    a, b = ring[:-1][None], ring[1:][None]
    t = np.clip(((P[:, None] - a) * (b - a)).sum(-1) / ((b - a) ** 2).sum(-1), 0, 1)
    dist = np.linalg.norm(P[:, None] - (a + t[..., None] * (b - a)), axis=-1).min(axis=1)
    inside = MPath(outer[:, :2]).contains_points(P)
    signed = np.where(inside, dist, -dist) / 0.0015
    u = np.clip((signed + 1) / 2, 0, 1)
    w = u * u * (3 - 2 * u)
    front = V[:, 2] > outer[:, 2].min() - 0.012
    return np.where(face_vertices & front, w, 0.0)


def _eyeball(d, names: list[str], used: np.ndarray, new: np.ndarray, part: str) -> np.ndarray:
    """The kept vertices of one eyeball, renumbered."""
    on = np.flatnonzero(d["vertex_part"] == names.index(part))
    kept = new[on]
    return kept[kept >= 0].astype(np.int32)


if __name__ == "__main__":
    raise SystemExit(main())
