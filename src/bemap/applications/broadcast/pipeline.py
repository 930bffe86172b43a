"""The broadcast pipeline: text -> timeline -> registered viseme surfaces -> frames -> video."""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.applications.broadcast.faces import FaceShape, _distinct_nearest, builtin_face_set
from bemap.applications.broadcast.head import (
    INTERIOR,
    animate_head,
    load_talking_head,
    talking_head_animation,
)
from bemap.applications.broadcast.text import (
    NEUTRAL,
    Syllable,
    Timeline,
    make_timeline,
    text_to_units,
    write_srt,
)
from bemap.applications.morph import build_morph
from bemap.applications.palette import MATERIALS
from bemap.applications.register import Landmarks
from bemap.errors import BemapError, LandmarkError
from bemap.mesh.core import TriMesh

__all__ = ["Broadcast", "broadcast", "broadcast_frames", "viseme_surfaces"]


@dataclass(frozen=True)
class Broadcast:
    """A rendered broadcast: its timeline, the common faces and the frames.

    ``audio`` says whether speech was muxed into the video; ``note`` says why not when
    it was asked for (no synthesizer), else None.
    """

    timeline: Timeline
    faces: IndexArray
    frames: FloatArray
    fps: int
    registration: list[dict]
    audio: bool = False
    note: str | None = None


def viseme_surfaces(face_set: dict[str, FaceShape], *, n_vertices: int | None = None,
                    progress: Callable[[str], None] | None = None
                    ) -> tuple[IndexArray, dict[str, FloatArray], list[dict]]:
    """Register every viseme surface onto the neutral face's remesh (one connectivity)."""
    names = [NEUTRAL] + [k for k in face_set if k != NEUTRAL]
    neutral = face_set[NEUTRAL]
    morph = build_morph([face_set[k].mesh for k in names],
                        [Landmarks(face_set[k].landmarks, neutral.landmarks) for k in names[1:]],
                        n_vertices=n_vertices, progress=progress)
    return morph.faces, dict(zip(names, morph.keyframes, strict=True)), morph.info


def broadcast_frames(timeline: Timeline, faces: IndexArray, surfaces: dict[str, FloatArray],
                     fps: int, *, symbol_shape: dict[str, str] | None = None) -> FloatArray:
    """(k, n, 3) frames: the registered mouth-shape surfaces blended along the timeline's
    coarticulated trajectory (`bemap.applications.broadcast.motion.mouth_weights`).

    Each frame is a convex combination of the surfaces (one connectivity, registered), so
    it never overshoots them. Segments pick their surface by viseme class, or by
    `symbol_shape` (symbol -> key of `surfaces`) for a face set given by a manifest.
    """
    from bemap.applications.broadcast.motion import Segment, mouth_weights

    def shape(seg: Segment) -> str:
        if symbol_shape is None or not seg.symbol:
            return seg.viseme
        return symbol_shape[seg.symbol]

    t = np.arange(int(np.ceil(timeline.duration * fps))) / fps
    names, w = mouth_weights(timeline, t, key=shape)
    K = np.stack([np.asarray(surfaces[n], dtype=np.float64) for n in names])
    return np.einsum("ks,snd->knd", w, K)


def broadcast(text: str, output: str | os.PathLike[str], *, fps: int = 25,
              size: tuple[int, int] = (640, 640), syllable_seconds: float = 0.3,
              latin: str = "refuse", face_set: dict[str, FaceShape] | None = None,
              n_vertices: int | None = None, subtitles: str = "srt",
              manifest: str | os.PathLike[str] | None = None, audio: bool = False,
              glb: str | os.PathLike[str] | None = None,
              head: TriMesh | None = None, head_landmarks: IndexArray | None = None,
              framing: str = "face", idle: bool = True,
              progress: Callable[[str], None] | None = None) -> Broadcast:
    """Turn Chinese text into a talking-face MP4 (with subtitles, optionally speech and a .glb).

    The face: by default bemap's built-in talking head (`load_talking_head`, the ICT
    FaceKit with teeth, tongue and eyes, driven by `VISEME_WEIGHTS`; nothing to
    register), framed on the face or, with ``framing="head"``, the whole head. A
    `manifest` (scanned faces) or a `face_set` goes through the paper's pipeline: balanced
    disk maps, registration onto the neutral face's remesh and the coarticulated blend of
    the registered mouth shapes (`broadcast_frames`). With a
    `head` (and its `head_landmarks`, paired in order with the face set's landmarks),
    that face is fused into the head (Section 5.4) and every frame blended into it.

    Parameters
    ----------
    subtitles : {"srt", "embed", "none"}, optional
        An ``.srt`` beside the video, a text track inside it, or neither.
    audio : bool, optional
        Speak the text with espeak-ng, each syllable timed by the synthesizer itself.
    idle : bool, optional
        The built-in head's idle life (`bemap.applications.broadcast.idle`: blinks, gaze,
        brows, head motion), the same for the same text; False keeps all but the mouth
        still.

    Raises
    ------
    TextError
        Empty text, no Chinese, unreadable characters.
    MeshError, LandmarkError
        From the face set's maps and registrations.
    ValueError
        Unknown `subtitles` or `framing`.
    ImportError
        Without pypinyin, pyvista or imageio-ffmpeg (``pip install 'bemap[broadcast]'``).
    """
    if subtitles not in ("srt", "embed", "none"):
        raise ValueError(f"subtitles must be 'srt', 'embed' or 'none', got {subtitles!r}")
    if framing not in ("face", "head"):
        raise ValueError(f"framing must be 'face' or 'head', got {framing!r}")
    units = text_to_units(text, latin=latin)
    speech = _speech(units) if audio else _Speech()
    timeline = make_timeline(units, syllable_seconds=syllable_seconds,
                             durations=speech.durations, releases=speech.releases)
    if speech.clips is not None and progress is not None:
        progress(f"speech: {timeline.duration:.1f} s, every syllable timed by the synthesizer")
    if manifest is None and face_set is None and head is None:
        a = _builtin_animation(timeline, fps, speech, framing=framing, idle=idle,
                               progress=progress)
    else:
        a = _scanned_animation(timeline, fps, manifest=manifest, face_set=face_set,
                               n_vertices=n_vertices, head=head, head_landmarks=head_landmarks,
                               progress=progress)
    if progress is not None:
        progress(f"{len(a.frames)} frames of {a.frames.shape[1]} vertices, "
                 f"{timeline.duration:.1f} s")
    _write_video(output, a, fps=fps, size=size, progress=progress)
    _write_tracks(output, timeline, speech, subtitles=subtitles)
    if glb is not None:
        _write_glb(glb, a, fps=fps, size=size)
    return Broadcast(timeline, a.faces, a.frames, fps, a.infos,
                     audio=speech.clips is not None, note=speech.note)


@dataclass(frozen=True)
class _Speech:
    """The spoken text: one clip per syllable at `rate`, their durations and the seconds into
    each where its sound becomes loud (all None without speech; `note` says why when it was
    asked for)."""

    clips: list | None = None
    rate: int = 0
    durations: list[float] | None = None
    note: str | None = None
    releases: list[float] | None = None


def _speech(units: list) -> _Speech:
    """Speak the syllables with the synthesizer, each timed by it; a silent `_Speech` with
    a note (and a warning) where none is installed."""
    from bemap.applications.broadcast.audio import (
        find_synthesizer,
        sound_onsets,
        speak_syllables,
        syllable_durations,
    )

    synth = find_synthesizer()
    if synth is None:
        import warnings

        note = "no Mandarin speech synthesizer found (install espeak-ng); the video is silent"
        warnings.warn(note, UserWarning, stacklevel=3)
        return _Speech(note=note)
    chars = [u.char for u in units if isinstance(u, Syllable)]
    clips, rate = speak_syllables(chars, synthesizer=synth)
    return _Speech(clips, rate, syllable_durations(clips, rate),
                   releases=sound_onsets(clips, rate))


@dataclass
class _Animation:
    """What the outputs need of the animated face: its faces (m, 3) and frames (k, n, 3),
    the view, the parts drawn in the video and the glb, per-vertex colours, the framing
    (`frame_vertices`, `zoom`), and for the built-in head its model and animation."""

    faces: IndexArray
    frames: FloatArray
    view: FloatArray | None = None
    parts: dict[str, IndexArray] | None = None
    video_parts: dict[str, IndexArray] | None = None
    frame_vertices: IndexArray | None = None
    colors: dict[str, FloatArray] | None = None
    zoom: float = 1.0
    head: Any = None
    anim: Any = None
    infos: list[dict] = field(default_factory=list)


def _builtin_animation(timeline: Timeline, fps: int, speech: _Speech, *, framing: str,
                       idle: bool, progress: Callable[[str], None] | None) -> _Animation:
    """bemap's talking head driven along the timeline (nothing to register)."""
    th = load_talking_head()
    loud = None
    if speech.clips is not None:   # the jaw follows the voice
        from bemap.applications.broadcast.audio import loudness

        n_frames = int(np.ceil(timeline.duration * fps))
        loud = loudness(speech.clips, speech.rate, timeline, np.arange(n_frames) / fps)
    anim = talking_head_animation(timeline, fps, head=th, idle=idle, loudness=loud)
    frames = animate_head(th, anim)
    # the lashes are translucent cards: in the video they cost an eighth of the render
    # time and read as eyeliner at this size; in glTF viewers they draw as dark bands
    # (their alpha sorts badly), so the glb leaves them out too: it shows the video
    parts = {k: v for k, v in th.parts.items() if k != "lashes"}
    # one colour per vertex for the skin (its lips) and the eyes (soft iris and pupil
    # edges, a limbal ring): one array, so the glb stores it once
    shade = th.skin_colors(MATERIALS)
    on_eyes = np.concatenate(th.eyeballs)
    shade[on_eyes] = th.eye_colors(MATERIALS)[on_eyes]
    inside = th.interior_colors(MATERIALS)    # darker with depth: a throat, dim back teeth
    if progress is not None:
        progress(f"the built-in head: {len(frames)} frames, no registration needed")
    return _Animation(th.faces, frames, view=np.array([0.0, 0.0, 1.0]), parts=parts,
                      video_parts=parts, frame_vertices=th.frame_vertices(framing),
                      colors={"skin": shade, "sclera": shade, "iris": shade, "pupil": shade,
                              **dict.fromkeys(INTERIOR, inside)},
                      zoom=1.3 if framing == "face" else 1.25, head=th, anim=anim)


def _scanned_animation(timeline: Timeline, fps: int, *, manifest: Any, face_set: Any,
                       n_vertices: int | None, head: TriMesh | None,
                       head_landmarks: IndexArray | None,
                       progress: Callable[[str], None] | None) -> _Animation:
    """The paper's pipeline: a face set's mouth shapes registered onto the neutral face's
    remesh and blended along the timeline; with a `head`, fused into it."""
    symbol_shape = None
    infos: list[dict] = []
    parts = None
    fm: Any = None
    faces_set: Any = None
    if manifest is not None:
        from bemap.applications.broadcast.manifest import load_manifest

        fm = load_manifest(manifest)
    else:
        faces_set = builtin_face_set() if face_set is None else face_set
    lm_points = None
    if head is not None:   # before any registration: the head's landmarks must pair
        lm_points = _face_landmark_points(fm, faces_set)
        _check_head_landmarks(head_landmarks, lm_points)
    if fm is not None:
        from bemap.applications.broadcast.manifest import manifest_surfaces

        # the lips split where the face stays a face; fused into a head it must stay a disk
        F, surfaces, hit, opening = manifest_surfaces(fm, n_vertices=n_vertices,
                                                      mouth=head is None, progress=progress)
        if progress is not None:
            progress("face set from the cache" if hit else "face set registered and cached")
        symbol_shape = fm.symbol_shape
        if opening.size:
            parts = {"skin": np.setdiff1d(np.arange(len(F)), opening), "backdrop": opening}
    else:
        F, surfaces, infos = viseme_surfaces(faces_set, n_vertices=n_vertices,
                                             progress=progress)
    frames = broadcast_frames(timeline, F, surfaces, fps, symbol_shape=symbol_shape)
    view = None
    if head is not None:
        assert head_landmarks is not None and lm_points is not None   # checked above
        Q = _distinct_nearest(surfaces[NEUTRAL], lm_points)
        # the landmarks' own trajectory: each shape's landmarks blended as its surface is
        marks = _shape_landmarks(fm, faces_set, surfaces, Q)
        motion = broadcast_frames(timeline, F, marks, fps, symbol_shape=symbol_shape) \
            - marks[NEUTRAL]
        F, frames, view, finfo, fused = _fuse_head(head, head_landmarks, F, surfaces[NEUTRAL],
                                                   frames, Q, motion, progress)
        infos.append(finfo)
        from bemap.applications.fuse import builtin_pair

        if head is builtin_pair().head:   # its eyeballs in its eye holes, its mouth inside
            F, frames, parts, colors = _with_builtin_eyes(head, F, frames, view)
            F, frames, drawn, colors = _with_builtin_mouth(head, F, frames, parts, colors,
                                                           fused, view / np.linalg.norm(view))
            # the glb stores every frame's every vertex: the mouth's inside would more than
            # double it (6.6 -> 15 MB for 1.5 s), so it is the video's alone
            return _Animation(F, frames, view=view, parts=parts, video_parts=drawn,
                              colors=colors, infos=infos)
    if parts is None:   # a face scan, or a scan fused into a head: all skin
        parts = {"skin": np.arange(len(F))}
    return _Animation(F, frames, view=view, parts=parts, video_parts=parts, infos=infos)


#: how far (head units, metres: 5 mm) the built-in mouth's inside sits back behind a
#: fused face's closed lips (`_with_builtin_mouth`)
TEETH_BACK = 0.005


def _with_builtin_mouth(head: TriMesh, F: IndexArray, frames: FloatArray,
                        parts: dict[str, IndexArray], colors: dict[str, FloatArray],
                        fused: FloatArray, view: FloatArray) -> tuple[IndexArray, FloatArray,
                                                    dict[str, IndexArray],
                                                    dict[str, FloatArray]]:
    """The built-in head's mouth inside (socket, throat, gums, teeth, tongue) added to its
    fused frames: moved with the fused nose (the skull) and opened by the head's own jawOpen
    shape as far as the fused lower lip drops from the fused neutral face `fused`."""
    from bemap.applications.broadcast.head import INTERIOR, load_talking_head
    from bemap.applications.fuse import builtin_pair
    from bemap.mesh.repair import remove_unreferenced

    th = load_talking_head()
    P = builtin_pair().head_landmarks
    kept = remove_unreferenced(TriMesh(th.vertices, th.faces[th.skin_faces])).kept_vertices
    inner = [th.faces[th.parts[p]] for p in INTERIOR]
    used = np.unique(np.concatenate(inner))
    base = th.vertices[used]
    jaw = th.model_offsets[th.model_names.index("jawOpen")]
    lower = P[65:68]                                      # the lower inner lip (Multi-PIE)
    per_unit = float(-jaw[kept[lower], 1].mean())         # its drop at jawOpen = 1
    drop = -(frames[:, lower, 1] - fused[lower, 1]).mean(axis=1)
    w = np.clip(drop / per_unit, 0.0, 1.0)
    nose = P[27:31]                                       # the bridge: the skull's motion
    skull = (frames[:, nose] - head.vertices[nose]).mean(axis=1)
    # lips pressed back (a closure) would meet the teeth: all of it goes back as far as
    # the lip point that went farthest back from the neutral
    lips = P[48:68]
    back = np.minimum(((frames[:, lips] - fused[lips]) @ view).min(axis=1), 0.0)
    # and back by TEETH_BACK while the jaw is closed: a slit left between nearly closed lips
    # shows the dim inside, not the front teeth's glint (the whole depth at rest, none at
    # a quarter of the jaw's opening and beyond)
    back -= TEETH_BACK * np.clip(1.0 - 4.0 * w, 0.0, 1.0)
    inside = base[None] + (skull + back[:, None] * view)[:, None, :] \
        + w[:, None, None] * jaw[used][None]
    n = frames.shape[1]
    out = np.concatenate([frames, inside], axis=1)
    faces, start = [F], len(F)
    parts = dict(parts)
    for p, Fi in zip(INTERIOR, inner, strict=True):
        faces.append(np.searchsorted(used, Fi) + n)
        parts[p] = np.arange(start, start + len(Fi))
        start += len(Fi)
    shade = np.zeros((len(out[0]), 3))
    shade[:n] = next(iter(colors.values()))
    shade[n:] = th.interior_colors(MATERIALS)[used]
    colors = {**{k: shade for k in colors}, **dict.fromkeys(INTERIOR, shade)}
    return np.vstack(faces), out, parts, colors


def _with_builtin_eyes(head: TriMesh, F: IndexArray, frames: FloatArray, view: FloatArray
                       ) -> tuple[IndexArray, FloatArray, dict[str, IndexArray],
                                  dict[str, FloatArray]]:
    """The built-in head's skin fused frames with its eyeballs added, each moved in every
    frame by the mean move of its eye's six landmarks across the face and, along the face's
    direction `view`, by the farthest move back of any of them: a scan's squint draws its
    lids back over the eyeball, whose iris (a flat disc in front) showed through the upper
    lid with the mean move alone. The parts skin, sclera, iris and pupil, and the eyes'
    colours (soft iris and pupil edges)."""
    from bemap.applications.broadcast.head import load_talking_head
    from bemap.applications.fuse import builtin_eyes

    e = builtin_eyes()
    n = head.n_vertices
    d = np.asarray(view, dtype=np.float64) / np.linalg.norm(view)
    eyes = np.broadcast_to(e.vertices, (len(frames), *e.vertices.shape)).copy()
    for ball, lm in zip(e.eyes, e.landmarks, strict=True):
        move = frames[:, lm] - head.vertices[lm]                     # (t, 6, 3)
        depth = move @ d                                             # (t, 6) along the view
        shift = move.mean(axis=1) + (depth.min(axis=1) - depth.mean(axis=1))[:, None] * d
        eyes[:, ball] += shift[:, None, :]
    out = np.concatenate([frames, eyes], axis=1)
    th = load_talking_head()   # builtin_eyes' faces: the sclera's, the iris's, the pupil's
    sizes = [th.parts[p].size for p in ("sclera", "iris", "pupil")]
    start = len(F) + np.concatenate([[0], np.cumsum(sizes)])
    parts = {"skin": np.arange(len(F)),
             **{p: np.arange(start[k], start[k + 1])
                for k, p in enumerate(("sclera", "iris", "pupil"))}}
    shade = np.zeros((n + len(e.vertices), 3))
    shade[n:] = e.colors
    colors = dict.fromkeys(("sclera", "iris", "pupil"), shade)
    return np.vstack([F, e.faces + n]), out, parts, colors


def _write_video(output: str | os.PathLike[str], a: _Animation, *, fps: int,
                 size: tuple[int, int], progress: Callable[[str], None] | None) -> None:
    from bemap.viz import render_mp4

    builtin_head = a.anim is not None   # closed and outward: back faces can be culled
    render_mp4(output, a.faces, a.frames, fps=fps, size=size, view=a.view, parts=a.video_parts,
               materials=MATERIALS, frame_vertices=a.frame_vertices, zoom=a.zoom,
               cull_back=builtin_head,
               multi_samples=1 if builtin_head else None, smooth_edges=builtin_head,
               vertex_colors=a.colors,
               progress=(lambda i, n: progress(f"rendered {i}/{n}") if i % 25 == 0 or i == n
                         else None) if progress is not None else None)


def _write_tracks(output: str | os.PathLike[str], timeline: Timeline, speech: _Speech, *,
                  subtitles: str) -> None:
    """The subtitles beside the video (``"srt"``) or in it (``"embed"``), and the speech."""
    if subtitles == "srt":
        write_srt(Path(output).with_suffix(".srt"), timeline)
    if speech.clips is None and subtitles != "embed":
        return
    import tempfile

    from bemap.applications.broadcast.audio import mux, write_speech

    with tempfile.TemporaryDirectory() as tmp:
        wav = None
        if speech.clips is not None:
            wav = Path(tmp) / "speech.wav"
            write_speech(wav, speech.clips, speech.rate, timeline)
        srt = None
        if subtitles == "embed":
            srt = Path(tmp) / "subtitles.srt"
            write_srt(srt, timeline)
        mux(output, wav=wav, srt=srt)


def _write_glb(glb: str | os.PathLike[str], a: _Animation, *, fps: int,
               size: tuple[int, int]) -> None:
    """The animation as glTF, seen from the video's camera: the built-in head as its
    shapes, their weights and its turns; a scanned face as one morph target per frame."""
    from bemap.io import GlbCamera, write_glb, write_glb_blendshapes
    from bemap.viz.video import VIEW_ANGLE, video_framing

    F, frames, parts = a.faces, a.frames, a.parts
    assert parts is not None
    _, centre, dist = video_framing(frames, F, view=a.view, frame_vertices=a.frame_vertices,
                                    zoom=a.zoom)
    camera = GlbCamera((float(centre[0]), float(centre[1]), float(centre[2])), dist,
                       float(np.radians(VIEW_ANGLE)), size[0] / size[1])
    keep = np.concatenate(list(parts.values()))
    glb_faces = F[np.sort(keep)]
    glb_parts = {k: np.searchsorted(np.sort(keep), v) for k, v in parts.items()}
    t_glb = np.arange(len(frames)) / fps
    if a.anim is not None:   # the built-in head: its shapes, their weights and its turns
        th, anim = a.head, a.anim
        write_glb_blendshapes(glb, glb_faces, th.vertices, th.model_offsets, anim.weights,
                              t_glb, names=th.model_names, parts=glb_parts,
                              materials=MATERIALS, view=a.view, camera=camera,
                              rotations=anim.rotations() if anim.pose.any() else None,
                              pivot=th.pivot, vertex_colors=a.colors)
    else:   # the vertices of its parts only (a fused head's mouth inside is the video's)
        used = np.unique(glb_faces)
        write_glb(glb, np.searchsorted(used, glb_faces), frames[:, used], t_glb,
                  parts=glb_parts, materials=MATERIALS, view=a.view, camera=camera)


def _face_landmark_points(fm: Any, face_set: Any) -> FloatArray:
    """The neutral face's landmark positions: from the manifest `fm`, else from the face
    set."""
    if fm is not None:
        return _manifest_landmark_points(fm)
    neutral = face_set[NEUTRAL]
    return neutral.mesh.vertices[neutral.landmarks]


def _check_head_landmarks(head_landmarks: IndexArray | None, lm_points: FloatArray) -> None:
    """`LandmarkError` unless the head's landmarks pair with the face's (`pair_landmarks`)."""
    from bemap.applications.fuse import pair_landmarks

    if head_landmarks is None:
        raise LandmarkError("a talking head needs the head's landmarks")
    pair_landmarks(np.asarray(head_landmarks), np.arange(len(lm_points)))


def _manifest_landmark_points(fm) -> FloatArray:
    """The neutral face's landmark positions from a manifest (its ordered list)."""
    from bemap.applications.landmarks import read_landmark_list
    from bemap.io import read_mesh

    mesh_path, lm_path = fm.neutral
    mesh = read_mesh(mesh_path)
    return mesh.vertices[read_landmark_list(lm_path, mesh, name=mesh_path.stem)]


def _shape_landmarks(fm: Any, face_set: Any, surfaces: dict[str, FloatArray], Q: IndexArray
                     ) -> dict[str, FloatArray]:
    """(q, 3) landmark positions of every shape in the neutral's landmark order: the shape's
    own (its scan's ordered list, or the built-in shape's landmarks), else its registered
    surface at the neutral's landmark vertices `Q`. Those are the remesh vertices nearest
    the neutral's landmarks: on closed lips one can lie across the contact line, and an
    open shape carries it with the other lip (chy_6's upper inner lip: 2.5 cm off)."""
    from bemap.applications.landmarks import read_landmark_list
    from bemap.io import read_mesh

    out: dict[str, FloatArray] = {}
    for name, X in surfaces.items():
        own = None
        if fm is not None:
            mesh_path, lm_path = fm.neutral if name == NEUTRAL else fm.shapes[name]
            mesh = read_mesh(mesh_path)
            try:
                own = mesh.vertices[read_landmark_list(lm_path, mesh, name=mesh_path.stem)]
            except (BemapError, ValueError):   # pairs, not an ordered list
                own = None
        elif face_set is not None and name in face_set:
            own = face_set[name].mesh.vertices[face_set[name].landmarks]
        out[name] = own if own is not None and len(own) == len(Q) else np.asarray(X)[Q]
    if fm is not None:
        from bemap.applications.broadcast.manifest import _sealed_keys

        _seal_lips(out, _sealed_keys(fm))
    return out


def _seal_lips(marks: dict[str, FloatArray], sealed: set[str]) -> None:
    """Close the inner lips of the bilabial shapes' landmarks as the neutral's are: each
    upper and lower inner-lip pair of the ibug layouts meets at its midpoint, apart as far
    as the neutral's pair (chy_2, the scanned closure, has them 2.0-2.7 mm apart, and the
    fused head's lips showed its teeth through the slit)."""
    from bemap.applications.landmarks import MOUTH_LAYOUTS, MOUTH_LIST_SIZES

    layout = {v: k for k, v in MOUTH_LIST_SIZES.items()}.get(len(marks[NEUTRAL]))
    if layout is None:
        return
    ring = np.asarray(MOUTH_LAYOUTS[layout])   # a corner, 3 upper, the other corner, 3 lower
    upper, lower = ring[[1, 2, 3]], ring[[7, 6, 5]]
    N = marks[NEUTRAL]
    half = 0.5 * (N[upper] - N[lower])
    for name in sealed & set(marks):
        X = marks[name].copy()
        mid = 0.5 * (X[upper] + X[lower])
        X[upper], X[lower] = mid + half, mid - half
        marks[name] = X


def _fuse_head(head: TriMesh, head_landmarks: IndexArray, F: IndexArray, neutral: FloatArray,
               frames: FloatArray, Q: IndexArray, motion: FloatArray,
               progress: Callable[[str], None] | None):
    """Fuse the neutral frame's face into `head` (the face's landmarks at its vertices `Q`),
    then blend every frame into it, its landmarks moved by `motion` (t, q, 3)."""
    from bemap.applications.fuse import face_direction, fuse, fuse_frames, pair_landmarks

    face = TriMesh(neutral, F)
    P, Qp, _ = pair_landmarks(np.asarray(head_landmarks), Q)
    fusion = fuse(head, face, P, Qp, progress=progress)
    where = {int(v): i for i, v in enumerate(Q)}
    out = fuse_frames(fusion, frames, landmark_motion=motion[:, [where[int(v)] for v in Qp]])
    view = face_direction(head, fusion.region)
    info = {"fusion": dict(fusion.report)}
    if progress is not None:
        progress(f"talking head: {head.n_vertices} vertices, the face blended over "
                 f"{fusion.region.vertices.size}")
    return head.faces, out, view, info, fusion.mesh.vertices
