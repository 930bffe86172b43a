"""Chinese virtual broadcasting (Section 5.3): text to Zhuyin to a mouth-shape timeline."""

from bemap.applications.broadcast.text import (
    SYMBOLS,
    TONE_MARKS,
    VISEMES,
    Keyframe,
    Pause,
    Syllable,
    TextError,
    Timeline,
    make_timeline,
    text_to_units,
    write_srt,
)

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
