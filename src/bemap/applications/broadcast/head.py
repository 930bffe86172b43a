"""bemap's built-in talking head: the ICT FaceKit model driven by a viseme table.

The asset ``bemap/data/ict_talking_head.npz`` is a compact subset of the ICT FaceKit
(MIT, (c) 2020 USC Institute for Creative Technologies; ``ICT-FaceKit-LICENSE.txt`` beside
it), made by ``tools/make_talking_head.py``: the skin of the face, head and neck, the mouth
socket, gums and tongue, teeth, eye sockets, eyeballs (sclera and iris) and eyelashes, with
20 of its 53 blendshapes. All shapes share one vertex order, so the correspondence between
mouth shapes is exact: no registration at run time. Every frame is
``neutral + sum_k w_k(t) offset_k``, the weights the coarticulated trajectory of the
timeline's mouth shapes (``VISEME_WEIGHTS`` blended by `motion.mouth_weights`), plus the
idle life of `idle` (blinks, gaze, brows, head motion).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from importlib import resources

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.applications.broadcast.idle import GAZE_SHAPES
from bemap.applications.broadcast.text import NEUTRAL, VISEMES, Timeline

__all__ = ["INTERIOR", "INTERIOR_DEPTH", "VISEME_WEIGHTS", "HeadAnimation", "TalkingHead",
           "animate_head", "head_weights", "load_talking_head", "talking_head_animation",
           "talking_head_frames"]

#: blendshape weights of each mouth shape (viseme class of ``text.VISEMES``); shapes not
#: named are 0. Bilabials close and press the lips, ㄈ rolls the lower lip under the upper
#: teeth, the rounded vowels pucker and funnel, the open vowels drop the jaw and part the
#: lips so the teeth show, the spread ones stretch the corners; ㄉㄊㄋㄌ raise the tongue's tip
#: to the alveolar ridge, the retroflex ㄓㄔㄕㄖ (with the velars) curl it part way.
VISEME_WEIGHTS: dict[str, dict[str, float]] = {
    NEUTRAL: {"mouthPress_L": 0.25, "mouthPress_R": 0.25},   # at rest: no teeth between the lips
    "closed": {"mouthPress_L": 0.5, "mouthPress_R": 0.5, "mouthRollLower": 0.15,
               "mouthRollUpper": 0.1},
    "labiodental": {"jawOpen": 0.08, "mouthRollLower": 0.7, "mouthUpperUp_L": 0.35,
                    "mouthUpperUp_R": 0.35, "mouthShrugLower": 0.2},
    "rounded": {"jawOpen": 0.12, "mouthPucker": 0.85, "mouthFunnel": 0.3},
    "spread": {"jawOpen": 0.08, "mouthStretch_L": 0.45, "mouthStretch_R": 0.45,
               "mouthSmile_L": 0.25, "mouthSmile_R": 0.25, "mouthUpperUp_L": 0.15,
               "mouthUpperUp_R": 0.15},
    "open": {"jawOpen": 0.6, "mouthLowerDown_L": 0.35, "mouthLowerDown_R": 0.35,
             "mouthUpperUp_L": 0.25, "mouthUpperUp_R": 0.25},
    "mid": {"jawOpen": 0.35, "mouthLowerDown_L": 0.2, "mouthLowerDown_R": 0.2,
            "mouthStretch_L": 0.15, "mouthStretch_R": 0.15},
    "alveolar": {"jawOpen": 0.2, "mouthLowerDown_L": 0.1, "mouthLowerDown_R": 0.1,
                 "tongueUp": 0.8},
    "velar": {"jawOpen": 0.25, "mouthLowerDown_L": 0.1, "mouthLowerDown_R": 0.1,
              "mouthStretch_L": 0.1, "mouthStretch_R": 0.1, "tongueUp": 0.3},
}



#: the parts inside the mouth, drawn darker with depth (`TalkingHead.interior_colors`), and
#: the depth (m behind the lips) where the darkening starts and where it reaches its floor
#: (a fraction of the part's colour)
INTERIOR = ("mouth", "throat", "gums", "teeth", "tongue")
INTERIOR_DEPTH = (0.002, 0.03, 0.1)

#: the eye's pupil and iris radii, as angles (degrees) from its gaze at the eyeball's centre,
#: the width of their soft edges, and how much darker the iris's rim is (`eye_colors`)
PUPIL_DEG, IRIS_DEG, EYE_EDGE, LIMBUS = 11.0, 30.0, 2.5, 0.45


@dataclass(frozen=True)
class TalkingHead:
    """The built-in head: neutral vertices, faces by material, blendshape offsets.

    Attributes
    ----------
    vertices : (n, 3) float array
        Neutral positions, metres; the face looks along +z, +y up.
    faces : (m, 3) int array
    parts : dict of str to (m_i,) int arrays
        Face indices per material (``skin``, ``teeth``, ``gums``, ``tongue``, ``mouth``,
        ``throat``, ``sclera``, ``iris``, ``pupil``, ``lashes``;
        `bemap.applications.palette.MATERIALS`).
    shape_names : tuple of str
    offsets : (s, n, 3) float array
        Blendshape minus neutral, per vertex, in the order of `shape_names`.
    landmarks : (68,) int array
        The Multi-PIE 68 landmark vertices (ICT FaceKit README).
    face_faces : (j,) int array
        The faces of the face part (forehead to chin), for framing.
    skin_faces : (k,) int array
        The faces of the face, head and neck skin.
    eyeballs : tuple of two int arrays
        The vertices of the left and the right eyeball (the gaze turns them).
    lip_weight : (n,) float array
        How much of the lips' colour each vertex takes: 1 on the lips, 0 off them, a
        smooth ramp across their border.
    """

    vertices: FloatArray
    faces: IndexArray
    parts: dict[str, IndexArray]
    shape_names: tuple[str, ...]
    offsets: FloatArray
    landmarks: IndexArray
    face_faces: IndexArray
    skin_faces: IndexArray
    eyeballs: tuple[IndexArray, IndexArray]
    lip_weight: FloatArray

    def eye_colors(self, palette: dict) -> FloatArray:
        """(n, 3) display colours of the eyeballs, by each vertex's angle from its eye's
        gaze (+z from the eyeball's centre): `palette`'s pupil within `PUPIL_DEG`, its iris
        to `IRIS_DEG`, darker towards its rim (the limbal ring), its sclera beyond, each edge
        a smoothstep `EYE_EDGE` degrees wide; the pupil is every vertex that close to the
        gaze's axis (the FaceKit's pupil is a tunnel through the sphere), and the sphere's
        back. Per vertex, the edges between the parts are blended across the faces instead
        of following them."""
        col = {k: np.asarray(palette[k].color[:3], dtype=np.float64)
               for k in ("pupil", "iris", "sclera")}
        out = np.tile(col["sclera"], (len(self.vertices), 1))

        def step(a: FloatArray, edge: float, width: float = EYE_EDGE) -> FloatArray:
            x = np.clip((a - edge + width / 2) / width, 0.0, 1.0)
            return (x * x * (3.0 - 2.0 * x))[:, None]

        for eye in self.eyeballs:   # the two eyes
            r = self.vertices[eye] - self.vertices[eye].mean(axis=0)
            radius = np.linalg.norm(r, axis=1)
            a = np.degrees(np.arccos(np.clip(r[:, 2] / radius, -1, 1)))
            c = col["iris"] * (1.0 - LIMBUS * step(a, IRIS_DEG - 4.0, 6.0))
            c = (1 - step(a, IRIS_DEG)) * c + step(a, IRIS_DEG) * col["sclera"]
            # the pupil by the distance from the gaze's axis: the FaceKit's pupil is a tunnel
            # through the sphere, whose walls and far end show through it
            off_axis = np.degrees(np.arcsin(np.clip(np.hypot(r[:, 0], r[:, 1])
                                                    / radius.mean(), 0, 1)))
            pupil = 1 - step(off_axis, PUPIL_DEG)
            # and the sphere's back, which only shows through that tunnel (the lids hide it)
            behind = np.clip((-r[:, 2] / radius.max() - 0.2) / 0.2, 0.0, 1.0)[:, None]
            pupil = np.maximum(pupil, behind)
            out[eye] = (1 - pupil) * c + pupil * col["pupil"]
        return out

    def interior_colors(self, palette: dict) -> FloatArray:
        """(n, 3) display colours of the mouth's inside (its ``INTERIOR`` parts): each part's
        colour in `palette`, darkened with depth behind the lips (`INTERIOR_DEPTH`) as the
        light that reaches into a mouth falls off, so the throat reads as deep and the back
        teeth and tongue do not shine like the front ones (the renderer has no shadows)."""
        out = np.zeros((len(self.vertices), 3))
        lips_z = float(self.vertices[self.landmarks[[62, 66]], 2].mean())
        near, far, floor = INTERIOR_DEPTH
        x = np.clip((lips_z - self.vertices[:, 2] - near) / (far - near), 0.0, 1.0)
        lit = 1.0 - (1.0 - floor) * x * x * (3 - 2 * x)
        for part in INTERIOR:   # a vertex two parts share takes the later one's colour
            vi = np.unique(self.faces[self.parts[part]])
            out[vi] = lit[vi, None] * np.asarray(palette[part].color[:3], dtype=np.float64)
        return out

    def skin_colors(self, palette: dict) -> FloatArray:
        """(n, 3) display colours of the skin: `palette`'s skin, blended into its lips
        by `lip_weight`."""
        skin = np.asarray(palette["skin"].color[:3], dtype=np.float64)
        lips = np.asarray(palette["lips"].color[:3], dtype=np.float64)
        w = self.lip_weight[:, None]
        return (1 - w) * skin + w * lips

    @property
    def model_names(self) -> tuple[str, ...]:
        """The animation's shapes: the blendshapes, then the gaze (`idle.GAZE_SHAPES`)."""
        return (*self.shape_names, *GAZE_SHAPES)

    @functools.cached_property
    def model_offsets(self) -> FloatArray:
        """(s + 2, n, 3) float32 offsets of `model_names`: the blendshapes, and each eyeball
        turned about its centre by one radian, linearised (yaw to +x, pitch up)."""
        gaze = np.zeros((2, *self.vertices.shape))
        for eye in self.eyeballs:   # over the two eyes
            r = self.vertices[eye] - self.vertices[eye].mean(axis=0)
            gaze[0, eye] = np.cross([0.0, 1.0, 0.0], r)     # d/da of the turn about +y
            gaze[1, eye] = np.cross([-1.0, 0.0, 0.0], r)    # about -x: +z tips up to +y
        return np.concatenate([self.offsets, gaze.astype(np.float32)])

    @functools.cached_property
    def pivot(self) -> FloatArray:
        """(3,) where the head turns: the top of the neck (its skin's middle in x and z, a
        third of the way up)."""
        V = self.vertices[np.unique(self.faces[self.skin_faces])]
        lo, hi = V.min(axis=0), V.max(axis=0)
        return np.array([(lo[0] + hi[0]) / 2, lo[1] + (hi[1] - lo[1]) / 3, (lo[2] + hi[2]) / 2])

    def frame_vertices(self, framing: str = "face") -> IndexArray:
        """The vertices a camera frames: ``"face"`` (the 68 landmarks' box grown by a
        quarter, and the crown above it) or ``"head"`` (the whole skin).

        Raises
        ------
        ValueError
            Another framing.
        """
        if framing == "head":
            return np.unique(self.faces[self.skin_faces])
        if framing != "face":
            raise ValueError(f"framing must be 'face' or 'head', got {framing!r}")
        P = self.vertices[self.landmarks]
        lo, hi = P.min(0), P.max(0)
        pad = 0.25 * (hi - lo)
        V = self.vertices
        inside = ((V >= lo - pad) & (V <= hi + pad)).all(axis=1)
        # and the crown above it, within the face's width: the top of the head in frame
        crown = (V[:, 1] > hi[1]) & (np.abs(V[:, 0] - (lo[0] + hi[0]) / 2) < 0.5 * (hi - lo)[0])
        skin = np.zeros(len(V), dtype=bool)
        skin[self.faces[self.skin_faces].ravel()] = True
        return np.flatnonzero((inside | crown) & skin)

    def pose(self, weights: dict[str, float]) -> FloatArray:
        """(n, 3) positions for blendshape weights ``{name: w}``.

        Raises
        ------
        KeyError
            A weight for a shape the head does not have.
        """
        X = self.vertices.copy()
        for name, w in weights.items():
            X += w * self.offsets[self.shape_names.index(name)]
        return X


@functools.lru_cache(maxsize=1)
def load_talking_head() -> TalkingHead:
    """The built-in ICT FaceKit head, read once per process from the package data."""
    with resources.files("bemap.data").joinpath("ict_talking_head.npz").open("rb") as fh:
        d = np.load(fh, allow_pickle=False)
        materials = [str(m) for m in d["materials"]]
        mat = d["face_material"]
        parts = {m: np.flatnonzero(mat == i) for i, m in enumerate(materials)
                 if (mat == i).any()}
        return TalkingHead(
            vertices=d["vertices"].astype(np.float64), faces=d["faces"].astype(np.int64),
            parts=parts, shape_names=tuple(str(s) for s in d["shape_names"]),
            offsets=d["shape_offsets"].astype(np.float32),
            landmarks=d["landmarks68"].astype(np.int64),
            face_faces=np.flatnonzero(d["face_region"]), skin_faces=np.flatnonzero(d["skin"]),
            eyeballs=(d["eyeball_left"].astype(np.int64), d["eyeball_right"].astype(np.int64)),
            lip_weight=d["lip_weight"].astype(np.float64))


def head_weights(timeline: Timeline, times: FloatArray, shape_names: tuple[str, ...], *,
                 blink: bool = True, idle: bool = True) -> FloatArray:
    """(k, s) blendshape weights at `times`: the coarticulated mouth trajectory
    (`bemap.applications.broadcast.motion.mouth_weights`) through `VISEME_WEIGHTS`, and
    the idle life's blinks, brows and lids (`bemap.applications.broadcast.idle`).

    Parameters
    ----------
    blink : bool, optional
        Keep the blinks (with `idle`).
    idle : bool, optional
        Add the idle life (False: the mouth alone).

    Examples
    --------
    >>> from bemap.applications.broadcast.text import make_timeline, text_to_units
    >>> tl = make_timeline(text_to_units("啊"))
    >>> W = head_weights(tl, np.array([0.0, tl.keyframes[2].time]), ("jawOpen",), blink=False)
    >>> W[:, 0].round(2).tolist()
    [0.0, 0.6]
    """
    from bemap.applications.broadcast.idle import idle_motion
    from bemap.applications.broadcast.motion import mouth_weights

    times = np.asarray(times, dtype=np.float64)
    shapes, w = mouth_weights(timeline, times)
    K = np.array([[VISEME_WEIGHTS[v].get(s, 0.0) for s in shape_names] for v in shapes])
    W = w @ K
    if idle:
        extra = idle_motion(timeline, times, shape_names).weights
        if not blink:
            for s in ("eyeBlink_L", "eyeBlink_R"):
                if s in shape_names:
                    extra[:, shape_names.index(s)] = 0.0
        W = W + extra
    return np.clip(W, 0.0, 1.0)


@dataclass(frozen=True)
class HeadAnimation:
    """The built-in head's whole animation, one row per frame.

    Attributes
    ----------
    weights : (k, s + 2) float32 array
        Weights of `TalkingHead.model_names` (blendshapes, then the gaze in radians).
    pose : (k, 3) float array
        Head yaw, pitch, roll (radians) about `TalkingHead.pivot`.
    """

    weights: FloatArray
    pose: FloatArray

    def rotations(self) -> FloatArray:
        """(k, 3, 3) the head's turn per frame: roll about z, after yaw about y, after pitch
        (up) about -x."""
        from scipy.spatial.transform import Rotation

        yaw, pitch, roll = self.pose.T
        return Rotation.from_euler("ZYX", np.column_stack([roll, yaw, -pitch])).as_matrix()


#: how far the jaw stays open at a syllable's quietest instant, as a fraction of its viseme's
#: opening (`talking_head_animation`'s `loudness`): the rest follows the voice
JAW_FLOOR = 0.55

#: the most the jaw's loudness scale may fall in one frame, as a factor (it rises at once)
JAW_RELEASE = 0.6


def talking_head_animation(timeline: Timeline, fps: int, *, head: TalkingHead | None = None,
                           blink: bool = True, idle: bool = True,
                           loudness: FloatArray | None = None) -> HeadAnimation:
    """The built-in head speaking `timeline`, one row per frame at `fps`.

    `loudness` (one value in [0, 1] per frame, `bemap.applications.broadcast.audio.loudness`
    of the synthesized speech) drives the jaw: its opening is scaled from `JAW_FLOOR` (silent)
    to 1 (the loudest), so it opens with each syllable's sound and closes as it fades
    (where the loudness falls, by at most a factor `JAW_RELEASE` a frame).
    """
    from bemap.applications.broadcast.idle import idle_motion

    head = load_talking_head() if head is None else head
    t = np.arange(int(np.ceil(timeline.duration * fps))) / fps
    W = head_weights(timeline, t, head.shape_names, blink=blink, idle=idle)
    if loudness is not None and "jawOpen" in head.shape_names:
        loud = np.clip(np.asarray(loudness, dtype=np.float64), 0.0, 1.0)
        if loud.shape != (len(t),):
            raise ValueError(f"loudness needs one value per frame ({len(t)}), got {loud.shape}")
        j = head.shape_names.index("jawOpen")
        # rising at once, falling by at most JAW_RELEASE a frame: a syllable's sound ends
        # within a frame or two, and the jaw closing with it on top of a closure's ramp
        # moved the lips 12.4 mm in one frame (smoothed both ways, a vowel after a b
        # opened late)
        held = loud.copy()
        for k in range(1, 4):
            held[k:] = np.maximum(held[k:], loud[:-k] * JAW_RELEASE ** k)
        loud = held
        W[:, j] *= JAW_FLOOR + (1.0 - JAW_FLOOR) * loud
    if idle:
        motion = idle_motion(timeline, t, head.shape_names)
        gaze, pose = motion.gaze, motion.pose
    else:
        gaze, pose = np.zeros((len(t), 2)), np.zeros((len(t), 3))
    return HeadAnimation(np.hstack([W, gaze]).astype(np.float32), pose)


def talking_head_frames(timeline: Timeline, fps: int, *, head: TalkingHead | None = None,
                        blink: bool = True, idle: bool = True) -> FloatArray:
    """(k, n, 3) float32 frames of the built-in head speaking `timeline` at `fps`."""
    head = load_talking_head() if head is None else head
    return animate_head(head, talking_head_animation(timeline, fps, head=head, blink=blink,
                                                     idle=idle))


def animate_head(head: TalkingHead, anim: HeadAnimation) -> FloatArray:
    """(k, n, 3) float32 frames: the shapes blended, then the head turned about its pivot."""
    S = head.model_offsets.reshape(len(head.model_names), -1)
    X = (head.vertices.astype(np.float32).ravel()[None, :] + anim.weights @ S).reshape(
        len(anim.weights), *head.vertices.shape)
    if np.any(anim.pose):
        p = head.pivot.astype(np.float32)
        R = anim.rotations().astype(np.float32)
        X = p + np.einsum("knd,kcd->knc", X - p, R)
    return X


def _check_table() -> None:
    unknown = set(VISEMES.values()) - set(VISEME_WEIGHTS)
    if unknown:  # pragma: no cover - a guard for editors of the table
        raise RuntimeError(f"VISEME_WEIGHTS lacks the viseme classes {sorted(unknown)}")


_check_table()
