"""``bemap broadcast TEXT -o OUT.mp4``: Chinese text to a talking-face video (Section 5.3)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from bemap.cli._common import (
    GLB_MAX_FRAMES,
    TEXT_MAX_CHARACTERS,
    Progress,
    UsageError,
    check_output_suffix,
    emit_json,
    float_arg,
    int_arg,
    plural,
    same_file,
    size_arg,
)
from bemap.errors import MeshIOError, require_extra

OPTIONS = ("json", "glb")


def add_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("text", nargs="?", help="the Chinese text ('-' or nothing: standard input)")
    p.add_argument("--text-file", metavar="FILE", help="read the text from a UTF-8 file")
    p.add_argument("-o", "--output", required=True, help="the video (.mp4); subtitles go beside")
    p.add_argument("--fps", type=int_arg("fps"), default=25,
                   help="video frames per second (default 25)")
    p.add_argument("--size", type=size_arg, default=(640, 640),
                   help="video size WxH (default 640x640)")
    p.add_argument("--syllable-seconds", type=float_arg("syllable_seconds"), default=0.3,
                   help="seconds per syllable without --audio (default 0.3); with --audio "
                        "the synthesizer times every syllable")
    p.add_argument("--latin", choices=("refuse", "skip"), default="refuse",
                   help="what to do with Latin letters (default: refuse)")
    p.add_argument("--vertices", type=int_arg("vertices"), default=None,
                   help="with --faces: vertices of the common face mesh (the built-in head's "
                        "mesh is fixed)")
    p.add_argument("--faces", metavar="DIR", help="a scanned face set: a folder with faces.json, "
                   "or the manifest itself (format: docs/formats.md, Face manifest)")
    p.add_argument("--subtitles", choices=("srt", "embed", "none"), default="srt",
                   help="an .srt beside the video (default), a text track inside the MP4, or "
                        "none")
    p.add_argument("--no-srt", action="store_true", help=argparse.SUPPRESS)  # = --subtitles none
    p.add_argument("--audio", action="store_true",
                   help="speak the text with espeak-ng's Mandarin voice, each syllable timed by "
                        "the synthesizer, and mux it in (silent, with a warning, where no "
                        "synthesizer is installed)")
    p.add_argument("--head", nargs="?", const="builtin", metavar="HEAD",
                   help="alone: frame the built-in talking head whole (with --faces: fuse the "
                        "scanned faces into the built-in head, or, for a face set of 20 "
                        "landmarks, bemap's generated one); with HEAD: fuse every frame into "
                        "that head model (Section 5.4)")
    p.add_argument("--head-landmarks", metavar="A.json",
                   help="the head's landmarks, in the order of the face set's (FILE or FILE#key)")
    p.add_argument("--still", action="store_true",
                   help="the built-in head without its idle life: no blinks, gaze shifts, brow "
                        "or head motion, only the mouth moves (by default they are drawn from "
                        "the text, the same every run)")


def _text(args: argparse.Namespace) -> str:
    if args.text_file:
        try:
            return Path(args.text_file).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise MeshIOError(f"cannot read the text file {args.text_file}: {exc}") from None
    if args.text is None or args.text == "-":
        return sys.stdin.read() if not sys.stdin.isatty() else ""
    return str(args.text)


def run(args: argparse.Namespace) -> int:
    from bemap.applications.broadcast import broadcast

    log = Progress(args)
    if args.text_file and args.text not in (None, "-"):
        raise UsageError("give the text either as TEXT or with --text-file, not both (TEXT "
                         "would be ignored)")
    if args.head_landmarks and args.head is None:
        raise UsageError("--head-landmarks goes with --head HEAD: without a head to fuse "
                         "into it would be ignored")
    subtitles = "none" if args.no_srt else args.subtitles
    srt = str(Path(args.output).with_suffix(".srt")) if subtitles == "srt" else None
    inputs = tuple(x for x in (args.text_file, args.head, args.head_landmarks) if x)
    check_output_suffix(args.output, (".mp4",), inputs=inputs)
    if args.glb:
        check_output_suffix(args.glb, (".glb",), inputs=(args.output, *inputs))
    if srt:
        for src in inputs:
            if same_file(Path(srt), Path(src)):
                raise MeshIOError(f"cannot write the subtitles {srt} (beside -o): it is the "
                                  f"input {src}; writing there would overwrite it: name "
                                  "another -o, or pass --subtitles embed|none")
    w, h = args.size
    if args.fps < 1 or args.syllable_seconds <= 0:
        raise UsageError("--fps and --syllable-seconds must be positive")
    text = _text(args)
    if len(text) > TEXT_MAX_CHARACTERS:
        raise UsageError(f"the text has {len(text)} characters; one broadcast takes at most "
                         f"{TEXT_MAX_CHARACTERS} (the documented limit): split it")
    if args.glb:
        # at most one frame per syllable-seconds * fps per character: refuse before any work
        est = int(np.ceil(len(text) * args.syllable_seconds * args.fps)) + 2
        if est > GLB_MAX_FRAMES:
            raise UsageError(f"--glb would hold about {est} frames; one glTF takes at most "
                             f"{GLB_MAX_FRAMES} (the documented limit): shorten the text or "
                             "lower --fps")
    builtin_set = args.faces is None and args.head in (None, "builtin")
    if builtin_set and args.vertices is not None:
        raise UsageError("--vertices sets the mesh of a scanned face set (--faces DIR); the "
                         "built-in head's mesh is fixed: drop --vertices")
    head = head_lm = None
    fusing = args.head not in (None, "builtin") or (args.head == "builtin" and args.faces)
    if fusing:
        require_extra("potpourri3d", "fuse", "broadcast --head (the face fused into a head)")
    if args.head == "builtin":
        if args.head_landmarks:
            raise UsageError("--head-landmarks goes with a HEAD file; the built-in head has "
                             "its own")
        if args.faces:
            head, head_lm = _builtin_head_for(args.faces)
    elif args.head is not None:
        if not args.head_landmarks:
            raise UsageError("--head HEAD needs --head-landmarks")
        from bemap.applications.landmarks import read_landmark_list
        from bemap.io import read_mesh

        head = read_mesh(args.head)
        head_lm = read_landmark_list(args.head_landmarks, head, name=Path(args.head).stem)
    b = broadcast(text, args.output, fps=args.fps, size=(w, h),
                  syllable_seconds=args.syllable_seconds, latin=args.latin,
                  n_vertices=args.vertices, subtitles=subtitles, glb=args.glb, progress=log,
                  manifest=args.faces, audio=args.audio, head=head, head_landmarks=head_lm,
                  framing="head" if args.head == "builtin" and not args.faces else "face",
                  idle=not args.still)
    report = {"output": args.output, "frames": len(b.frames), "fps": b.fps,
              "seconds_of_video": len(b.frames) / b.fps, "syllables": len(b.timeline.cues),
              "vertices": int(b.frames.shape[1]), "head": args.head, "audio": b.audio,
              "glb": args.glb, "idle": not args.still,
              "subtitles": subtitles,
              "srt": srt,
              "note": b.note}
    if args.json:
        emit_json(report)
    elif not args.quiet:
        print(f"broadcast of {plural(len(b.timeline.cues), 'syllable')}: "
              f"{plural(len(b.frames), 'frame')} "
              f"({report['seconds_of_video']:.1f} s of video, "
              f"{'with speech' if b.audio else 'silent'}) -> {args.output}")
    return 0


def _builtin_head_for(manifest: str) -> tuple[Any, Any]:
    """The head `--faces DIR --head` fuses into: the built-in talking head's skin (the ICT
    FaceKit head, ibug-68 landmarks, eyes and mouth open) where the face set's landmark list
    pairs with it (68 points, or the 51 without the jaw), else bemap's generated head (the
    20 landmarks of bemap's own face set)."""
    from bemap.applications.broadcast.faces import head_surface
    from bemap.applications.broadcast.manifest import load_manifest
    from bemap.applications.fuse import builtin_pair, pair_landmarks
    from bemap.applications.landmarks import read_landmark_list
    from bemap.errors import BemapError
    from bemap.io import read_mesh

    try:
        mesh_path, lm_path = load_manifest(manifest).neutral
        count = len(read_landmark_list(lm_path, read_mesh(mesh_path), name=mesh_path.stem))
        pair = builtin_pair()
        pair_landmarks(pair.head_landmarks, np.arange(count))
    except (BemapError, ValueError):   # the broadcast says what is wrong with the face set
        hs = head_surface()
        return hs.mesh, hs.landmarks
    return pair.head, pair.head_landmarks

