"""Chinese virtual broadcasting (Section 5.3): text -> Zhuyin -> timeline -> talking face."""

from bemap.applications.broadcast.faces import (
    ARTICULATION,
    FEATURES,
    FaceShape,
    builtin_face_set,
    face_surface,
)
from bemap.applications.broadcast.pipeline import (
    Broadcast,
    broadcast,
    broadcast_frames,
    viseme_surfaces,
)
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
    "ARTICULATION",
    "FEATURES",
    "SYMBOLS",
    "TONE_MARKS",
    "VISEMES",
    "Broadcast",
    "FaceShape",
    "Keyframe",
    "Pause",
    "Syllable",
    "TextError",
    "Timeline",
    "broadcast",
    "broadcast_frames",
    "builtin_face_set",
    "face_surface",
    "make_timeline",
    "text_to_units",
    "viseme_surfaces",
    "write_srt",
]
