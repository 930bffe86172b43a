"""Chinese virtual broadcasting (Section 5.3): text -> Zhuyin -> timeline -> talking face."""

from bemap.applications.broadcast.faces import (
    ARTICULATION,
    FEATURES,
    FaceShape,
    builtin_face_set,
    face_surface,
)
from bemap.applications.broadcast.motion import DOMINANCE, Segment, mouth_weights, speech_segments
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
    "DOMINANCE",
    "FEATURES",
    "SYMBOLS",
    "TONE_MARKS",
    "VISEMES",
    "Broadcast",
    "FaceShape",
    "Keyframe",
    "Pause",
    "Segment",
    "Syllable",
    "TextError",
    "Timeline",
    "broadcast",
    "broadcast_frames",
    "builtin_face_set",
    "face_surface",
    "make_timeline",
    "mouth_weights",
    "speech_segments",
    "text_to_units",
    "viseme_surfaces",
    "write_srt",
]
