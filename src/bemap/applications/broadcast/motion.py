r"""Speech motion: mouth shapes as one continuous trajectory, with coarticulation.

Each phonetic segment of a timeline (a Zhuyin symbol) has a target mouth shape, a centre
:math:`c_s` and a *dominance* that rises and decays around it (Cohen and Massaro's
coarticulation model):

.. math::

    D_s(t) = \alpha_s \, e^{-|t - c_s| / \tau_s(t)},

with :math:`\tau_s` the segment's reach before its centre and after it. The speaking mouth
at time :math:`t` is the dominance-weighted mean of all the targets,
:math:`w(t) = \sum_s D_s(t)\, T_s / \sum_s D_s(t)`: neighbours overlap, so the shapes of a
syllable flow into each other and into the next syllable's, rising and falling with no
held plateau and no jump; a rounded vowel reaches far back (its rounding already shapes
the consonant before it, as in 黄's h); ㄈ dominates strongly and briefly, so the lower lip
still meets the teeth; the other consonants dominate weakly and take on their vowel's shape.

Bilabials (ㄅㄆㄇ) are closures, not shapes passed through: each seals the lips over its
keyframe's `seal` interval (silent, before its release into the vowel) with ramps of
`SEAL_RAMP` seconds in and out, a seal envelope :math:`c(t)` that mixes the closed shape over
the mouth (rest and flowing trajectory alike), :math:`(1 - c)\, m(t) + c\, T_{closed}`; so
the lips meet for the closure alone and the vowel after it opens as far as it would after
any consonant. After a pause the mouth leaves the rest while the lips are sealed: rest,
closure, vowel.

Pauses (and the time before the first and after the last syllable) rest the mouth: a
voicing envelope :math:`v(t)`, 0 at rest and 1 while speaking, with smooth ramps of
`RAMP` seconds (the mouth closes as the last sound before a pause ends, and leaves the
rest before the next sound, as speakers do), mixes the two:
:math:`(1 - v)\, T_{rest} + v\, w(t)`.

The weights are convex (non-negative, summing to one), so they blend blendshape weights
(`bemap.applications.broadcast.head`) and registered face surfaces
(`bemap.applications.broadcast.pipeline.broadcast_frames`) alike.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from bemap._typing import FloatArray
from bemap.applications.broadcast.text import NEUTRAL, Keyframe, Timeline

__all__ = ["DOMINANCE", "SEAL_RAMP", "Segment", "mouth_weights", "speech_segments"]

#: per viseme class: dominance strength alpha, reach before and after the centre (seconds,
#: at the default 0.3 s syllable; scaled with the syllable's length)
DOMINANCE: dict[str, tuple[float, float, float]] = {
    "closed": (30.0, 0.040, 0.035),       # ㄅㄆㄇ without a seal (a timeline made by hand)
    "labiodental": (8.0, 0.045, 0.040),   # ㄈ: lower lip to upper teeth
    "rounded": (2.0, 0.130, 0.080),       # ㄨㄩㄛ...: rounding is anticipated
    "open": (1.6, 0.075, 0.075),
    "mid": (1.4, 0.070, 0.070),
    "spread": (1.4, 0.070, 0.065),
    "alveolar": (0.5, 0.035, 0.030),      # ㄉㄊㄋㄌ, sibilants: the vowel shapes them
    "velar": (0.5, 0.035, 0.030),
    NEUTRAL: (1.0, 0.060, 0.060),         # a rest (its own envelope, `RAMP`)
}

#: seconds the mouth takes to leave a rest for speech, or to come back to it
RAMP = 0.14

#: seconds the lips take to close onto a bilabial's seal, and to open from it into the
#: vowel (lips part at about 0.3 m/s: a full opening takes about 0.1 s)
SEAL_RAMP = (0.12, 0.13)

#: the shortest and longest scale of the reaches, relative to the 0.3 s syllable
_SCALE = (0.6, 1.6)


@dataclass(frozen=True)
class Segment:
    """One target of the trajectory.

    Attributes
    ----------
    centre : float
        Seconds.
    half : float
        Half the length of its flat top (a pause's rest; 0 for a symbol).
    viseme : str
        Its viseme class.
    symbol : str
        The Zhuyin symbol ("" for a rest).
    alpha, before, after : float
        Dominance strength and reaches (seconds).
    seal : (float, float) or None
        A bilabial's sealed seconds (`bemap.applications.broadcast.text.Keyframe.seal`):
        it is mixed in by its seal envelope, not by dominance.
    ramps : (float, float)
        A seal's closing and opening seconds: `SEAL_RAMP`, or longer, up to the centres of
        the shapes before and after it (a long vowel is left and reached gradually); half
        the closing one after a rest (the lips are together already).
    """

    centre: float
    half: float
    viseme: str
    symbol: str
    alpha: float
    before: float
    after: float
    seal: tuple[float, float] | None = None
    ramps: tuple[float, float] = SEAL_RAMP


def _segment(t0: float, t1: float, k: Keyframe, scale: float) -> Segment:
    a, b, c = DOMINANCE[k.viseme]
    s = float(np.clip(scale, *_SCALE))
    half = (t1 - t0) / 2 if k.viseme == NEUTRAL else 0.0
    return Segment((t0 + t1) / 2, half, k.viseme, k.symbol, a, b * s, c * s, k.seal)


def speech_segments(timeline: Timeline) -> list[Segment]:
    """The timeline's segments: one per symbol (at its keyframe; a syllable's last symbol
    at the middle of its reach and hold), one rest per run of neutral keyframes."""
    keys = timeline.keyframes
    cue_len = {round(a, 9): b - a for a, b, _ in timeline.cues}
    starts = np.array(sorted(cue_len))
    out: list[Segment] = []
    i = 0
    while i < len(keys):
        k = keys[i]
        j = i
        if k.viseme == NEUTRAL:                     # a rest: the run of neutral keys
            while j + 1 < len(keys) and keys[j + 1].viseme == NEUTRAL:
                j += 1
        elif j + 1 < len(keys) and keys[j + 1].symbol == k.symbol \
                and keys[j + 1].viseme == k.viseme:  # a syllable's last shape, reached and held
            j += 1
        # the syllable this segment belongs to sets the scale of its reaches
        at = np.searchsorted(starts, k.time + 1e-9) - 1
        length = cue_len[starts[at]] if at >= 0 and k.viseme != NEUTRAL else 0.3
        t0, t1 = keys[i].time, keys[j].time
        if k.viseme == NEUTRAL and i == 0:
            t0 = -1.0                               # at rest before the first syllable
        if k.viseme == NEUTRAL and j == len(keys) - 1:
            t1 = timeline.duration + 1.0            # and after the last
        out.append(_segment(t0, t1, k, length / 0.3))
        i = j + 1
    for n, seg in enumerate(out):   # a seal's ramps reach the shapes on either side
        if seg.seal is None:
            continue
        before, after = SEAL_RAMP
        if n > 0 and out[n - 1].viseme != NEUTRAL:
            before = max(before, seg.seal[0] - out[n - 1].centre)
        elif n > 0:           # from a rest: the lips are together already, they only press
            before = 0.5 * before
        if n + 1 < len(out) and out[n + 1].viseme != NEUTRAL:
            after = max(after, out[n + 1].centre - seg.seal[1])
        out[n] = replace(seg, ramps=(before, after))
    return out


def mouth_weights(timeline: Timeline, times: FloatArray, *,
                  key: Callable[[Segment], str] = lambda s: s.viseme
                  ) -> tuple[list[str], FloatArray]:
    """Convex weights of the mouth shapes at `times`: the coarticulated trajectory.

    Parameters
    ----------
    timeline : Timeline
    times : (k,) float array
        Seconds.
    key : callable, optional
        The shape a segment targets (default: its viseme class; a face manifest maps
        symbols to its own shapes).

    Returns
    -------
    shapes : list of str
        The shapes that occur, in order of first occurrence.
    weights : (k, len(shapes)) float array
        Non-negative, each row summing to one.

    Examples
    --------
    >>> from bemap.applications.broadcast.text import make_timeline, text_to_units
    >>> tl = make_timeline(text_to_units("啊"))
    >>> shapes, W = mouth_weights(tl, np.array([0.0, tl.keyframes[2].time]))
    >>> shapes, W.sum(axis=1).round(12).tolist(), bool(W[1, shapes.index("open")] > 0.9)
    (['neutral', 'open'], [1.0, 1.0], True)
    """
    segs = speech_segments(timeline)
    t = np.asarray(times, dtype=np.float64)
    rests = [s for s in segs if s.viseme == NEUTRAL]
    speech = [s for s in segs if s.viseme != NEUTRAL]
    flow = [s for s in speech if s.seal is None]
    seals = [s for s in speech if s.seal is not None]
    names = [key(s) for s in segs]
    shapes = list(dict.fromkeys(names))
    out = np.zeros((len(t), len(shapes)))
    v = _voicing(t, rests, speech)
    if rests:
        out[:, shapes.index(key(rests[0]))] += 1.0 - v
    voiced = v if rests else np.ones_like(t)
    if flow:
        T = t[:, None]
        c = np.array([s.centre for s in flow])[None, :]
        reach = np.where(T < c, np.array([s.before for s in flow])[None, :],
                         np.array([s.after for s in flow])[None, :])
        # log-domain: far from every centre the raw dominances underflow, their ratios do not
        logd = np.log(np.array([s.alpha for s in flow]))[None, :] - np.abs(T - c) / reach
        d = np.exp(logd - logd.max(axis=1, keepdims=True))
        d /= d.sum(axis=1, keepdims=True)
        A = np.zeros((len(flow), len(shapes)))
        A[np.arange(len(flow)), [shapes.index(key(s)) for s in flow]] = 1.0
        out += voiced[:, None] * (d @ A)
    elif rests:
        out[:, shapes.index(key(rests[0]))] += voiced
    if seals:   # a seal holds the lips shut over the rest and the flow alike
        C = _seal_envelopes(t, seals)                       # (k, closures)
        total = C.max(axis=1)
        share = C * (total / np.maximum(C.sum(axis=1), 1e-12))[:, None]
        B = np.zeros((len(seals), len(shapes)))
        B[np.arange(len(seals)), [shapes.index(key(s)) for s in seals]] = 1.0
        out = (1.0 - total)[:, None] * out + share @ B
    return shapes, out


def _seal_envelopes(t: FloatArray, seals: list[Segment]) -> FloatArray:
    """(k, j) each closure's seal envelope: 1 over its seal, 0 elsewhere but on its ramps
    (`Segment.ramps`) before it (closing) and after it (opening).

    A ramp moves the lips at a constant speed once under way (a soft start over its first
    quarter, from the shape it leaves; linear into the contact): for a given length it is
    the ramp with the lowest top speed short of a kink at both ends (1.14 / length, where
    a smoothstep's is 1.5 / length).
    """
    a = np.array([s.seal[0] for s in seals if s.seal is not None])[None, :]
    b = np.array([s.seal[1] for s in seals if s.seal is not None])[None, :]
    close, open_ = (np.array(r)[None, :] for r in zip(*(s.ramps for s in seals), strict=True))
    T = np.asarray(t)[:, None]
    x = np.clip(np.minimum((T - (a - close)) / close, ((b + open_) - T) / open_), 0.0, 1.0)
    return _soft_ramp(x)


def _soft_ramp(x: FloatArray, soft: float = 0.25) -> FloatArray:
    """A ramp over x in [0, 1] at a constant speed once under way: a soft start over its
    first `soft`, linear into 1 (the lowest top speed short of a kink at both ends,
    1.14 / length where a smoothstep's is 1.5 / length)."""
    top = 1.0 / (1.0 - soft / 2)
    return np.where(x < soft, top * x * x / (2 * soft), top * (x - soft / 2))


def _voicing(t: FloatArray, rests: list[Segment], speech: list[Segment]) -> FloatArray:
    """(k,) 0 at rest, 1 while speaking.

    A rest spans its pause's neutral keyframes; the mouth leaves it `RAMP` seconds
    before the next syllable's first shape (so at most from the pause's start), or while
    the lips are sealed when that shape is a closure (hidden by it: the mouth goes from
    rest to closed to the vowel), and reaches it `RAMP` seconds after leaving the last
    shape before the pause (at most `RAMP` before the pause's start, at the latest half-way
    into the pause, and `RAMP` before it leaves the rest again); a smoothstep out of the rest
    and, into it, the soft ramp of a closure (`_soft_ramp`: a lower top speed).
    """
    v = np.ones_like(t)
    centres = np.array([s.centre for s in speech])
    for r in rests:   # over pauses (a handful per line)
        a, b = max(r.centre - r.half, 0.0), r.centre + r.half   # the line starts at 0
        later = [s for s in speech if s.centre > b]
        before = centres[centres < a]
        nxt = min(later, key=lambda s: s.centre) if later else None
        if nxt is not None and nxt.seal is not None:
            up0, up1 = max(nxt.seal[0], a), nxt.seal[1]
        else:
            up1 = nxt.centre if nxt is not None else np.inf     # the next shape, fully there
            up0 = max(up1 - RAMP, a)
        # the mouth closes over RAMP from the last shape (at most RAMP before the pause), into
        # the pause where that shape comes late (after the sound, as lips lag), but rests for
        # RAMP before it leaves the rest again (a closure leaves it as the lips start to press)
        leave = up0 if nxt is None or nxt.seal is None else up0 - 0.5 * SEAL_RAMP[0]
        down0 = max(a - RAMP, before.max()) if before.size else -np.inf
        down1 = min(max(a, down0 + RAMP), 0.5 * (a + b), max(a, leave - RAMP))
        ramp_up = np.clip((t - up0) / max(up1 - up0, 1e-9), 0.0, 1.0)
        ramp_down = np.clip((down1 - t) / max(down1 - down0, 1e-9), 0.0, 1.0)
        up = ramp_up * ramp_up * (3 - 2 * ramp_up)
        down = 1.0 - _soft_ramp(1.0 - ramp_down)     # leaving the shape softly, into the rest
        v = np.minimum(v, np.where(t >= up0, up, np.where(t <= down1, down, 0.0)))
    return v
