"""The colours of the faces bemap animates: one non-metal PBR material per part.

The talking head's parts (`bemap.applications.broadcast.head.TalkingHead.parts`) and the
morph's skin and mouth opening are drawn with these, in the glTF (`bemap.io.write_glb`)
and in the video (`bemap.viz.render_mp4`) alike.
"""

from __future__ import annotations

from bemap.io import Material

__all__ = ["MATERIALS"]

#: non-metal PBR materials (glTF ``pbrMetallicRoughness``) of the parts bemap animates
MATERIALS: dict[str, Material] = {
    "skin": Material((0.80, 0.62, 0.50, 1.0), 0.55),
    "lips": Material((0.74, 0.46, 0.43, 1.0), 0.45),   # a tint of the skin (per vertex)
    "teeth": Material((0.93, 0.90, 0.82, 1.0), 0.35),
    "gums": Material((0.45, 0.19, 0.20, 1.0), 0.5),
    "tongue": Material((0.66, 0.34, 0.35, 1.0), 0.45),
    "mouth": Material((0.22, 0.07, 0.07, 1.0), 0.9),
    "throat": Material((0.06, 0.02, 0.02, 1.0), 0.95),
    # a morph's mouth opening (`bemap.applications.morph.Morph.opening`): unlit, so the strip
    # behind the lips reads as a dark inside, not as a lit, streaked wall
    "backdrop": Material((0.10, 0.03, 0.03, 1.0), 0.95, unlit=True),
    "sclera": Material((0.95, 0.94, 0.92, 1.0), 0.3),
    # the FaceKit's pupil and iris are flat discs facing the camera: shiny, they light up
    # whole, which reads as a hole in the eye
    "iris": Material((0.30, 0.19, 0.11, 1.0), 0.8),
    "pupil": Material((0.02, 0.02, 0.02, 1.0), 0.95),
    "lashes": Material((0.20, 0.14, 0.11, 0.25), 0.8),
}
