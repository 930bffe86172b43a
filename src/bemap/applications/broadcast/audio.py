"""Speech for the broadcast: Mandarin from espeak-ng's ``cmn`` voice, muxed into the MP4."""

from __future__ import annotations

import dataclasses
import os
import shutil
import subprocess
import wave
from pathlib import Path

from bemap.applications.broadcast.text import Timeline
from bemap.errors import BemapError
from bemap.io import atomic_path

__all__ = ["find_synthesizer", "mux_audio", "scale_timeline", "speak"]


def find_synthesizer() -> str | None:
    """Path of espeak-ng (or espeak) where installed, else None."""
    return shutil.which("espeak-ng") or shutil.which("espeak")


def speak(text: str, wav: str | os.PathLike[str], *, synthesizer: str) -> float:
    """Speak `text` with the Mandarin voice into a WAV file; return its duration in seconds.

    Raises
    ------
    BemapError
        If the synthesizer fails.
    """
    try:
        subprocess.run([synthesizer, "-v", "cmn", "-w", os.fspath(wav), text], check=True,
                       capture_output=True, timeout=120)
        with wave.open(os.fspath(wav)) as w:
            return w.getnframes() / w.getframerate()
    except (subprocess.SubprocessError, OSError, wave.Error) as exc:
        raise BemapError(f"speech synthesis with {Path(synthesizer).name} failed: {exc}") from None


def scale_timeline(timeline: Timeline, duration: float) -> Timeline:
    """Stretch the timeline uniformly to `duration` seconds (syllables follow the speech)."""
    f = duration / timeline.duration
    keys = [dataclasses.replace(k, time=k.time * f) for k in timeline.keyframes]
    cues = [(a * f, b * f, t) for a, b, t in timeline.cues]
    return Timeline(keys, cues, duration)


def mux_audio(video: str | os.PathLike[str], wav: str | os.PathLike[str]) -> None:
    """Add the WAV as an AAC track to the MP4, in place (atomically)."""
    import imageio_ffmpeg

    exe = imageio_ffmpeg.get_ffmpeg_exe()
    with atomic_path(video) as tmp:
        res = subprocess.run([exe, "-y", "-loglevel", "error", "-i", os.fspath(video), "-i",
                              os.fspath(wav), "-c:v", "copy", "-c:a", "aac",
                              "-movflags", "+faststart", "-f", "mp4", os.fspath(tmp)],
                             capture_output=True, text=True, timeout=300)
        if res.returncode != 0:
            raise BemapError(f"muxing the speech into the video failed: {res.stderr.strip()[:200]}")
