"""Idle life for the built-in head: blinks, gaze shifts, brows with the speech, head motion.

Everything is drawn from one seeded generator (`seed_of`: the text's own hash), so a
text always gives the same video; ``idle=False`` in `bemap.applications.broadcast.broadcast`
(``--still`` on the command line) turns it all off, blinks included.

* **Blinks** at natural intervals: a renewal process (1.8 s plus a gamma-distributed wait,
  3.8 s on average), each blink closing in 70 ms and opening in 130 ms.
* **Gaze**: saccades every 0.8 to 2.5 s to a small target near the camera (a few degrees),
  each reached in 50 ms; the lids follow (the eye-look blendshapes), the eyeballs turn.
* **Brows**: raised at the start of each phrase and, less, on falling-tone syllables.
* **Head**: a slow sway (three incommensurate sinusoids per axis, about 1.5 degrees) and a
  small nod at each phrase's start.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

from bemap._typing import FloatArray
from bemap.applications.broadcast.text import Timeline

__all__ = ["GAZE_SHAPES", "IdleMotion", "idle_motion", "seed_of"]

#: the two gaze pseudo-shapes the head adds to its blendshapes: the eyeballs turned by one
#: radian to the head's +x (yaw) and up (pitch), linearised (0.5 % of the radius at 0.1 rad)
GAZE_SHAPES = ("gazeYaw", "gazePitch")

#: the eye-look blendshapes' gaze angle at weight 1 (radians, about 20 degrees)
LOOK_ANGLE = 0.35


@dataclass(frozen=True)
class IdleMotion:
    """What the head does besides speaking, per frame.

    Attributes
    ----------
    weights : (k, s) float array
        Blendshape weights (blinks, brows, lids) in the order of the head's shape names,
        zero for the mouth's shapes.
    gaze : (k, 2) float array
        Eyeball yaw (towards the head's +x, its left) and pitch (up), radians.
    pose : (k, 3) float array
        Head yaw, pitch (nodding down is negative), roll, radians.
    """

    weights: FloatArray
    gaze: FloatArray
    pose: FloatArray


def seed_of(timeline: Timeline) -> int:
    """A seed from the timeline's text and timing: the same text, the same motion."""
    key = "|".join(f"{a:.3f},{b:.3f},{c}" for a, b, c in timeline.cues)
    return int.from_bytes(hashlib.sha256(key.encode("utf-8")).digest()[:8], "little")


def _bump(t: FloatArray, start: float, rise: float, fall: float) -> FloatArray:
    """0 -> 1 -> 0: a smoothstep up over `rise` seconds from `start`, down over `fall`."""
    u = np.clip((t - start) / rise, 0.0, 1.0)
    d = np.clip((t - start - rise) / fall, 0.0, 1.0)
    return np.where(t < start + rise, u * u * (3 - 2 * u), 1 - d * d * (3 - 2 * d))


def _phrase_starts(timeline: Timeline) -> list[int]:
    """Indices of the cues that open a phrase (the first, and each one after a pause)."""
    out = []
    for i, (a, _, _) in enumerate(timeline.cues):
        if i == 0 or a - timeline.cues[i - 1][1] > 0.05:
            out.append(i)
    return out


def idle_motion(timeline: Timeline, times: FloatArray, shape_names: tuple[str, ...], *,
                seed: int | None = None) -> IdleMotion:
    """The idle life of the built-in head at `times`.

    Parameters
    ----------
    timeline : Timeline
    times : (k,) float array
        Seconds.
    shape_names : tuple of str
        The head's blendshapes (those it lacks are left out).
    seed : int, optional
        Default `seed_of` the timeline.

    Returns
    -------
    IdleMotion

    Examples
    --------
    >>> from bemap.applications.broadcast.text import make_timeline, text_to_units
    >>> tl = make_timeline(text_to_units("你好"))
    >>> t = np.arange(50) / 25
    >>> a = idle_motion(tl, t, ("eyeBlink_L",))
    >>> b = idle_motion(tl, t, ("eyeBlink_L",))
    >>> bool(np.array_equal(a.pose, b.pose)), a.weights.shape, a.gaze.shape
    (True, (50, 1), (50, 2))
    """
    rng = np.random.default_rng(seed_of(timeline) if seed is None else seed)
    t = np.asarray(times, dtype=np.float64)
    end = max(float(t.max(initial=0.0)), timeline.duration) + 1.0
    W = np.zeros((len(t), len(shape_names)))

    def add(name: str, values: FloatArray) -> None:
        if name in shape_names:
            W[:, shape_names.index(name)] += values

    # blinks: a renewal process
    blink = np.zeros_like(t)
    s = rng.uniform(0.6, 1.8)
    while s < end:   # over blinks (one every few seconds)
        blink = np.maximum(blink, _bump(t, s, 0.07, 0.13))
        s += 1.8 + rng.gamma(2.0, 1.0)
    add("eyeBlink_L", blink)
    add("eyeBlink_R", blink)
    # gaze: saccades to targets near the camera, held between them
    gaze = np.zeros((len(t), 2))
    s, current = rng.uniform(0.5, 1.5), np.zeros(2)
    while s < end:   # over saccades
        target = np.clip(rng.normal(0.0, [0.045, 0.03]), [-0.1, -0.07], [0.1, 0.07])
        if rng.uniform() < 0.35:   # most saccades come back to the camera
            target = np.zeros(2)
        u = np.clip((t - s) / 0.05, 0.0, 1.0)[:, None]
        step = u * u * (3 - 2 * u)
        gaze = np.where((t >= s)[:, None], current + step * (target - current), gaze)
        current = target
        s += rng.uniform(0.8, 2.5)
    yaw, pitch = gaze[:, 0], gaze[:, 1]
    add("eyeLookUp_L", np.maximum(pitch, 0) / LOOK_ANGLE)
    add("eyeLookUp_R", np.maximum(pitch, 0) / LOOK_ANGLE)
    add("eyeLookDown_L", np.maximum(-pitch, 0) / LOOK_ANGLE)
    add("eyeLookDown_R", np.maximum(-pitch, 0) / LOOK_ANGLE)
    add("eyeLookOut_L", np.maximum(yaw, 0) / LOOK_ANGLE)   # to its left: the left eye out
    add("eyeLookIn_R", np.maximum(yaw, 0) / LOOK_ANGLE)
    add("eyeLookIn_L", np.maximum(-yaw, 0) / LOOK_ANGLE)
    add("eyeLookOut_R", np.maximum(-yaw, 0) / LOOK_ANGLE)
    # brows: up at each phrase's start, a little on falling tones
    brow = np.zeros_like(t)
    nod = np.zeros_like(t)
    starts = set(_phrase_starts(timeline))
    for i, (a, b, text) in enumerate(timeline.cues):   # over syllables
        amp = 0.3 if i in starts else 0.15 if "ˋ" in text else 0.0
        if amp:
            brow = np.maximum(brow, amp * _bump(t, a - 0.08, 0.12, max(b - a, 0.15)))
        if i in starts:
            nod = nod + _bump(t, a - 0.05, 0.18, 0.35)
    for name in ("browInnerUp_L", "browInnerUp_R", "browOuterUp_L", "browOuterUp_R"):
        add(name, brow)
    # head: a slow sway and a nod per phrase
    sway = np.radians([1.5, 1.2, 0.8])
    pose = np.zeros((len(t), 3))
    for axis in range(3):   # over yaw, pitch, roll
        f = rng.uniform(0.11, 0.45, size=3)
        ph = rng.uniform(0, 2 * np.pi, size=3)
        wave = np.sin(2 * np.pi * f[None, :] * t[:, None] + ph[None, :]).sum(axis=1) / 3
        pose[:, axis] = sway[axis] * wave
    pose[:, 1] -= np.radians(1.5) * nod
    return IdleMotion(np.clip(W, 0.0, 1.0), gaze, pose)
