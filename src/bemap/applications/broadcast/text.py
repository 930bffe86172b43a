"""Chinese text -> syllables -> Mandarin phonetic symbols (Zhuyin) -> a mouth-shape timeline.

The first stage of the virtual broadcast (Section 5.3): pypinyin gives the
phrase-aware reading of each character in Zhuyin (Bopomofo), so polyphonic
characters are read in context (银行行长: ㄧㄣˊ ㄏㄤˊ ㄏㄤˊ ㄓㄤˇ); punctuation and spaces
become pauses with a closed, neutral mouth; digits are read as Chinese numerals
digit by digit; Latin letters are refused (or skipped on request).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from bemap.errors import BemapError
from bemap.io import atomic_path

__all__ = [
    "SYMBOLS",
    "TONE_MARKS",
    "VISEMES",
    "Keyframe",
    "Pause",
    "Syllable",
    "TextError",
    "Timeline",
    "make_timeline",
    "text_to_units",
    "write_srt",
]

#: the 37 Mandarin phonetic symbols: 21 initials, 3 medials, 13 finals
SYMBOLS = tuple("ㄅㄆㄇㄈㄉㄊㄋㄌㄍㄎㄏㄐㄑㄒㄓㄔㄕㄖㄗㄘㄙ" "ㄧㄨㄩ" "ㄚㄛㄜㄝㄞㄟㄠㄡㄢㄣㄤㄥㄦ")
TONE_MARKS = {"ˊ": 2, "ˇ": 3, "ˋ": 4, "˙": 5}

#: mouth-shape class (viseme) of each symbol, from articulatory phonetics: lip closure
#: (bilabials), lower lip to teeth (labiodental), lip rounding (u, ü, o and the o/u
#: off-glides), lip spreading (i and the alveolo-palatal and dental sibilants), jaw
#: opening (a and its diphthongs), a mid opening (e, ei, en, eng, er), and two
#: tongue-shaped near-neutral mouths (alveolar and velar stops, retroflexes).
VISEMES: dict[str, str] = {
    **dict.fromkeys("ㄅㄆㄇ", "closed"),
    "ㄈ": "labiodental",
    **dict.fromkeys("ㄨㄩㄛㄡ", "rounded"),
    **dict.fromkeys("ㄧㄐㄑㄒㄗㄘㄙ", "spread"),
    **dict.fromkeys("ㄚㄞㄢㄤㄠ", "open"),
    **dict.fromkeys("ㄜㄝㄟㄣㄥㄦ", "mid"),
    **dict.fromkeys("ㄉㄊㄋㄌ", "alveolar"),
    **dict.fromkeys("ㄍㄎㄏㄓㄔㄕㄖ", "velar"),
}
NEUTRAL = "neutral"

_DIGITS = dict(zip("0123456789", "零一二三四五六七八九", strict=True))
_LONG_PAUSE = set("。！？!?；;…\n")
_PUNCT = set("，、,：:；;。！？!?…「」『』（）()《》〈〉“”‘’\"'—-·.\n\t ")


class TextError(BemapError, ValueError):
    """Text that cannot be broadcast (empty, no Chinese, unreadable characters)."""


@dataclass(frozen=True)
class Syllable:
    """One Chinese character read as one syllable."""

    char: str
    zhuyin: str            # with its tone mark, e.g. "ㄔㄨㄤˊ"
    symbols: tuple[str, ...]
    tone: int              # 1-4, 5 for the neutral tone


@dataclass(frozen=True)
class Pause:
    """Punctuation or space: a closed, neutral mouth."""

    char: str
    long: bool


Unit = Syllable | Pause


def _syllable(char: str, zhuyin: str) -> Syllable:
    tone = 1
    marks = [c for c in zhuyin if c in TONE_MARKS]
    if marks:
        tone = TONE_MARKS[marks[-1]]
    symbols = tuple(c for c in zhuyin if c not in TONE_MARKS)
    unknown = [s for s in symbols if s not in VISEMES]
    if not symbols or unknown:
        raise TextError(f"cannot read {char!r}: its Zhuyin {zhuyin!r} has symbols outside the 37")
    return Syllable(char, zhuyin, symbols, tone)


def text_to_units(text: str, *, latin: str = "refuse") -> list[Syllable | Pause]:
    """Split Chinese text into syllables (with Zhuyin) and pauses.

    Parameters
    ----------
    text : str
    latin : {"refuse", "skip"}, optional
        What to do with Latin letters and other non-Chinese characters.

    Returns
    -------
    list of Syllable and Pause

    Raises
    ------
    TextError
        Empty text, text with no Chinese character, or Latin letters with
        ``latin="refuse"``.

    Examples
    --------
    >>> [u.zhuyin for u in text_to_units("银行行长") if isinstance(u, Syllable)]
    ['ㄧㄣˊ', 'ㄏㄤˊ', 'ㄏㄤˊ', 'ㄓㄤˇ']
    """
    if latin not in ("refuse", "skip"):
        raise ValueError(f"latin must be 'refuse' or 'skip', got {latin!r}")
    if not text or not text.strip():
        raise TextError("the text is empty; give some Chinese text to broadcast")
    from pypinyin import Style, pinyin

    spoken = "".join(_DIGITS.get(c, c) for c in text)
    readings = pinyin(spoken, style=Style.BOPOMOFO, heteronym=False, errors=lambda s: s)
    units: list[Syllable | Pause] = []
    pos = 0
    for item in readings:
        reading = item[0]
        char = spoken[pos]
        if "\u4e00" <= char <= "\u9fff" or "\u3400" <= char <= "\u4dbf":
            units.append(_syllable(char, reading))
            pos += 1
            continue
        for c in reading:  # a run of non-Chinese characters, one per character
            pos += 1
            if c in _PUNCT or c.isspace():
                units.append(Pause(c, c in _LONG_PAUSE))
            elif latin == "skip":
                continue
            else:
                raise TextError(f"cannot read {c!r} (position {pos}): only Chinese characters, "
                                "digits and punctuation are read; pass latin='skip' "
                                "(--latin skip) to leave other characters out")
    if not any(isinstance(u, Syllable) for u in units):
        raise TextError(f"the text {text[:20]!r} has no Chinese character to read")
    return units


@dataclass(frozen=True)
class Keyframe:
    """A mouth shape reached at a time.

    A bilabial (ㄅㄆㄇ) is a closure rather than a shape passed through: its `time` is the
    release (the burst, where its syllable's sound starts) and `seal` the seconds
    ``(start, end)`` the lips are sealed, ending at the release.
    """

    time: float
    viseme: str
    symbol: str
    seal: tuple[float, float] | None = None


@dataclass(frozen=True)
class Timeline:
    """Keyframes of mouth shapes and the subtitle cues of a text.

    Attributes
    ----------
    keyframes : list of Keyframe
        Increasing times; a neutral keyframe opens and closes the timeline and
        holds through every pause.
    cues : list of (start, end, text)
        One per syllable: the character and its Zhuyin.
    duration : float
        Seconds.
    """

    keyframes: list[Keyframe]
    cues: list[tuple[float, float, str]]
    duration: float

    def distinct_keyframes(self) -> tuple[np.ndarray, list[Keyframe]]:
        """(k,) times and keyframes with a keyframe at the same time as the one before it
        dropped (the first is kept): the knots an interpolation needs."""
        times = np.array([k.time for k in self.keyframes])
        keep = np.concatenate([[True], np.diff(times) > 1e-9])
        return times[keep], [k for k, ok in zip(self.keyframes, keep, strict=True) if ok]


#: seconds after a syllable's onset at which its first mouth shape is reached
ONSET_LEAD = 0.03

#: a bilabial's release, seconds after its syllable's onset (the burst), and how long the
#: lips are sealed before it: a closure is silent and lasts about 60-100 ms
RELEASE, SEAL_SECONDS = ONSET_LEAD, 0.06

#: the silence a bilabial's closure puts before its syllable after another syllable
#: (`make_timeline`): the lips shut 20 ms after the sound before stops (half the loudness
#: window, `bemap.applications.broadcast.audio.LOUDNESS_WINDOW`) and stay shut until the
#: release; this much silence after that sound, counting the release's own
CLOSURE_GAP = SEAL_SECONDS + 0.02


def make_timeline(units: list[Syllable | Pause], *, syllable_seconds: float = 0.3,
                  pause_seconds: float = 0.25, long_pause_seconds: float = 0.5,
                  lengthen_before_pause: float = 1.4,
                  durations: list[float] | None = None,
                  releases: list[float] | None = None) -> Timeline:
    """Give each syllable a duration and its symbols keyframes inside it.

    A syllable of k symbols starting at t with duration d reaches its first symbol's
    mouth shape at t + `ONSET_LEAD` (the sound's onset), spreads the others up to
    t + 0.6 d and holds the last until t + 0.75 d; a syllable right before a pause lasts
    `lengthen_before_pause` times longer; pauses hold the neutral mouth (a keyframe at
    each end of the pause).

    A bilabial initial (ㄅㄆㄇ) is a silent closure: after another syllable it puts
    silence before its syllable's sound (`CLOSURE_GAP` up to its release), and its lips
    are sealed for `SEAL_SECONDS` up to its release at t + `RELEASE` (or where `releases`
    says its sound starts), `Keyframe.seal`.

    Parameters
    ----------
    units : list of Syllable and Pause
    syllable_seconds : float, optional
        Every syllable's duration, unless `durations` gives them.
    pause_seconds, long_pause_seconds : float, optional
        After a comma; after a full stop.
    lengthen_before_pause : float, optional
    durations : list of float, optional
        One duration per syllable (from the speech synthesizer): used as they are.
    releases : list of float, optional
        One per syllable: seconds into its sound where it becomes loud (the synthesizer's
        burst, `bemap.applications.broadcast.audio.sound_onsets`); a bilabial is released
        30 ms before (at most 0.05 s in, and half-way to its next shape).

    Raises
    ------
    ValueError
        Non-positive durations, or a `durations` list of another length.

    Examples
    --------
    >>> tl = make_timeline(text_to_units("好，"))
    >>> [k.viseme for k in tl.keyframes]
    ['neutral', 'velar', 'open', 'open', 'neutral', 'neutral']
    """
    if min(syllable_seconds, pause_seconds, long_pause_seconds) <= 0:
        raise ValueError("durations must be positive")
    n_syl = sum(isinstance(u, Syllable) for u in units)
    if durations is not None and (len(durations) != n_syl or min(durations, default=1) <= 0):
        raise ValueError(f"expected {n_syl} positive syllable durations, got {durations!r}")
    if releases is not None and (len(releases) != n_syl or min(releases, default=0) < 0):
        raise ValueError(f"expected {n_syl} non-negative syllable releases, got {releases!r}")
    t = 0.1
    keys = [Keyframe(0.0, NEUTRAL, "")]
    cues = []
    syl = 0
    for i, u in enumerate(units):
        if isinstance(u, Pause):
            d = long_pause_seconds if u.long else pause_seconds
            keys.append(Keyframe(t + 0.15 * d, NEUTRAL, ""))
            keys.append(Keyframe(t + d, NEUTRAL, ""))
            t += d
            continue
        nxt = units[i + 1] if i + 1 < len(units) else None
        if durations is not None:
            d = durations[syl]
        else:
            d = syllable_seconds * (lengthen_before_pause if nxt is None or isinstance(nxt, Pause)
                                    else 1.0)
        k = len(u.symbols)
        lead = min(ONSET_LEAD, 0.25 * d)
        sealed = VISEMES[u.symbols[0]] == "closed"
        if sealed:   # released at the burst, about 30 ms before the vowel's loud onset,
            r = RELEASE if releases is None else min(max(releases[syl] - 0.03, 0.0), 0.05)
            r = min(r, 0.5 * (0.6 * d - lead) / max(k - 1, 1) + 0.5 * lead)  # half-way to the next
            if i > 0 and isinstance(units[i - 1], Syllable):
                t += max(CLOSURE_GAP - r, 0.0)   # the sound stops while the lips are shut
        for j, s in enumerate(u.symbols):
            at = t + lead + (0.6 * d - lead) * j / max(k - 1, 1)
            if j == 0 and sealed:
                at = t + r
                keys.append(Keyframe(at, "closed", s, (at - SEAL_SECONDS, at)))
                continue
            keys.append(Keyframe(at, VISEMES[s], s))
        syl += 1
        keys.append(Keyframe(t + 0.75 * d, VISEMES[u.symbols[-1]], u.symbols[-1]))
        cues.append((t, t + d, f"{u.char} {u.zhuyin}"))
        t += d
    if keys[-1].viseme != NEUTRAL:
        keys.append(Keyframe(t + 0.2, NEUTRAL, ""))
        t += 0.2
    return Timeline(keys, cues, t + 0.1)


def _srt_time(s: float) -> str:
    ms = round(s * 1000)
    h, ms = divmod(ms, 3_600_000)
    m, ms = divmod(ms, 60_000)
    sec, ms = divmod(ms, 1000)
    return f"{h:02d}:{m:02d}:{sec:02d},{ms:03d}"


def write_srt(path: str | os.PathLike[str], timeline: Timeline) -> None:
    """Write the subtitle cues (character and Zhuyin per syllable) as an .srt file."""
    lines = []
    for i, (a, b, text) in enumerate(timeline.cues, start=1):
        lines += [str(i), f"{_srt_time(a)} --> {_srt_time(b)}", text, ""]
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines), encoding="utf-8")
