"""Speech for the broadcast: Mandarin from espeak-ng (`mandarin_voice`), muxed into the MP4."""

from __future__ import annotations

import functools
import os
import shutil
import subprocess
import wave
from pathlib import Path

import numpy as np

from bemap.applications.broadcast.text import Timeline
from bemap.errors import BemapError
from bemap.io import atomic_path

__all__ = ["find_synthesizer", "loudness", "mandarin_voice", "mux", "sound_onsets", "speak",
           "speak_syllables", "speech_signal", "syllable_durations", "write_speech"]


def find_synthesizer() -> str | None:
    """Path of espeak-ng (or espeak) where installed, else None."""
    return shutil.which("espeak-ng") or shutil.which("espeak")


@functools.cache
def mandarin_voice(synthesizer: str) -> str:
    """The synthesizer's Mandarin voice that reads its own pinyin as pinyin.

    espeak-ng 1.51 turns each character into pinyin with a tone digit (八 -> ``ba1``) and
    its ``cmn`` voice then reads that Latin text as *English* ("ba one"); its
    ``cmn-latn-pinyin`` voice reads it as Mandarin. Older versions have ``cmn`` alone,
    which reads pinyin as pinyin.
    """
    try:
        listed = subprocess.run([synthesizer, "--voices=cmn"], capture_output=True, text=True,
                                timeout=30, check=False).stdout
    except (subprocess.SubprocessError, OSError):
        return "cmn"
    return "cmn-latn-pinyin" if "cmn-latn-pinyin" in listed.split() else "cmn"


def speak(text: str, wav: str | os.PathLike[str], *, synthesizer: str) -> float:
    """Speak `text` with the Mandarin voice into a WAV file; return its duration in seconds.

    Raises
    ------
    BemapError
        If the synthesizer fails.
    """
    try:
        subprocess.run([synthesizer, "-v", mandarin_voice(synthesizer), "-w", os.fspath(wav),
                        text], check=True, capture_output=True, timeout=120)
        with wave.open(os.fspath(wav)) as w:
            return w.getnframes() / w.getframerate()
    except (subprocess.SubprocessError, OSError, wave.Error) as exc:
        raise BemapError(f"speech synthesis with {Path(synthesizer).name} failed: {exc}") from None


def speak_syllables(chars: list[str], *, synthesizer: str) -> tuple[list[np.ndarray], int]:
    """Each syllable spoken on its own by the synthesizer: its samples, silence trimmed.

    Timing every syllable from the synthesizer itself makes the mouth follow the voice
    exactly (a syllable's sound starts at its cue); the price is a more even, word-by-word
    prosody than a whole sentence spoken at once.

    Returns
    -------
    clips : list of (k_i,) int16 arrays
    rate : int
        Samples per second.

    Raises
    ------
    BemapError
        If the synthesizer fails.
    """
    import tempfile

    clips: list[np.ndarray] = []
    rate = 0
    with tempfile.TemporaryDirectory() as tmp:
        for i, ch in enumerate(chars):  # one synthesizer call per syllable
            wav = Path(tmp) / f"{i}.wav"
            speak(ch, wav, synthesizer=synthesizer)
            with wave.open(os.fspath(wav)) as w:
                rate = w.getframerate()
                x = np.frombuffer(w.readframes(w.getnframes()), dtype="<i2")
            loud = np.flatnonzero(np.abs(x.astype(np.int32)) > 0.04 * max(int(np.abs(x).max()), 1))
            clips.append(x[loud[0]:loud[-1] + 1].copy() if loud.size else x[:0].copy())
    return clips, rate


def sound_onsets(clips: list[np.ndarray], rate: int, *, level: float = 0.25) -> list[float]:
    """Seconds into each clip where its sound becomes loud: the first 10 ms whose RMS reaches
    `level` times the clip's loudest 10 ms (a stop's burst is quiet; its vowel is not)."""
    out = []
    w = max(1, rate // 100)
    for c in clips:
        x = c.astype(np.float64)
        n = len(x) // w
        if n == 0:
            out.append(0.0)
            continue
        rms = np.sqrt((x[: n * w].reshape(n, w) ** 2).mean(axis=1))
        out.append(float(np.argmax(rms >= level * rms.max())) * w / rate)
    return out


def syllable_durations(clips: list[np.ndarray], rate: int, *, shortest: float = 0.12
                       ) -> list[float]:
    """Seconds of each syllable: its sound, at least `shortest` (a mouth needs time)."""
    return [max(len(c) / rate, shortest) for c in clips]


def speech_signal(clips: list[np.ndarray], rate: int, timeline: Timeline) -> np.ndarray:
    """(n,) int16 samples: each syllable's sound starting at its cue, silence between."""
    n = int(np.ceil(timeline.duration * rate))
    out = np.zeros(n, dtype=np.int16)
    for (start, _, _), clip in zip(timeline.cues, clips, strict=True):
        i = round(start * rate)
        seg = clip[: max(n - i, 0)]
        out[i:i + len(seg)] = seg
    return out


#: the loudness window (seconds, centred on each frame's time) and the level that reads as 1:
#: that percentile of the voiced frames' RMS
LOUDNESS_WINDOW, LOUDNESS_PERCENTILE = 0.04, 95.0


def loudness(clips: list[np.ndarray], rate: int, timeline: Timeline, t: np.ndarray
             ) -> np.ndarray:
    """(len(t),) the speech's loudness at times `t`, in [0, 1]: the RMS over
    `LOUDNESS_WINDOW` around each time, over the `LOUDNESS_PERCENTILE` of the voiced
    times' RMS (clipped at 1); 0 in silence.

    Examples
    --------
    >>> from bemap.applications.broadcast.text import make_timeline, text_to_units
    >>> tl = make_timeline(text_to_units("八"), durations=[0.5])    # its sound from 0.1 s
    >>> clip = (8000 * np.sin(np.arange(4000) / 5)).astype(np.int16)   # 0.25 s at 16 kHz
    >>> loudness([clip], 16000, tl, np.array([0.0, 0.1, 0.24, 0.4])).round(2).tolist()
    [0.0, 0.71, 1.0, 0.0]
    """
    x = speech_signal(clips, rate, timeline).astype(np.float64) / 32768.0
    cs = np.concatenate([[0.0], np.cumsum(x * x)])
    half = max(1, round(LOUDNESS_WINDOW * rate / 2))
    i = np.clip(np.round(np.asarray(t) * rate).astype(np.int64), 0, len(x))
    lo, hi = np.clip(i - half, 0, len(x)), np.clip(i + half, 0, len(x))
    rms = np.sqrt(np.maximum(cs[hi] - cs[lo], 0.0) / np.maximum(hi - lo, 1))
    voiced = rms[rms > 1e-4]
    if voiced.size == 0:
        return np.zeros(len(rms))
    return np.clip(rms / np.percentile(voiced, LOUDNESS_PERCENTILE), 0.0, 1.0)


def write_speech(path: str | os.PathLike[str], clips: list[np.ndarray], rate: int,
                 timeline: Timeline) -> None:
    """A mono WAV with each syllable's sound starting at its cue (silence in between)."""
    out = speech_signal(clips, rate, timeline)
    with wave.open(os.fspath(path), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(rate)
        w.writeframes(out.tobytes())


def mux(video: str | os.PathLike[str], *, wav: str | os.PathLike[str] | None = None,
        srt: str | os.PathLike[str] | None = None) -> None:
    """Add a WAV as an AAC track and / or an SRT as a text (``mov_text``) track, in place.

    The index stays at the front (``+faststart``). The write is atomic.

    Raises
    ------
    BemapError
        If ffmpeg fails.
    """
    import imageio_ffmpeg

    if wav is None and srt is None:
        return
    exe = imageio_ffmpeg.get_ffmpeg_exe()
    args = [exe, "-y", "-loglevel", "error", "-i", os.fspath(video)]
    maps = ["-map", "0:v"]
    if wav is not None:
        args += ["-i", os.fspath(wav)]
        maps += ["-map", f"{len(maps) // 2}:a"]
    if srt is not None:
        args += ["-i", os.fspath(srt)]
        maps += ["-map", f"{len(maps) // 2}:s"]
    codecs = ["-c:v", "copy", "-c:a", "aac", "-c:s", "mov_text"]
    with atomic_path(video) as tmp:
        res = subprocess.run([*args, *maps, *codecs, "-movflags", "+faststart", "-f", "mp4",
                              os.fspath(tmp)], capture_output=True, text=True, timeout=300)
        if res.returncode != 0:
            raise BemapError(f"adding the speech or subtitles to the video failed: "
                             f"{res.stderr.strip()[:200]}")
