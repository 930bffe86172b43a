"""Make docs/talking_head_strip.png: the built-in talking head saying 你好世界，爸妈 (the middle
frame of each syllable: teeth on the open ones, lips closed on the bilabials), and
docs/talking_head_whole.png: 啊木 with --head framing.

Usage: python tools/talking_head_strip.py
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import imageio_ffmpeg
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from bemap.applications.broadcast import broadcast

ROOT = Path(__file__).resolve().parents[1]


def _frames(path: Path) -> list[np.ndarray]:
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    w, h = meta["size"]
    return [np.frombuffer(f, np.uint8).reshape(h, w, 3) for f in reader]


def strip(text: str, framing: str, out: Path, crop: float) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        b = broadcast(text, Path(tmp) / "s.mp4", framing=framing, subtitles="none")
        frames = _frames(Path(tmp) / "s.mp4")
    # the middle of each syllable: where its mouth shape is held
    from pypinyin import Style, pinyin

    # (no CJK font needed: the characters are labelled in pinyin). One frame in the middle
    # of each syllable, where its vowel is held; for a bilabial initial also the frame at
    # its consonant's key, where the lips close
    picks = []
    for a, c, label in b.timeline.cues:
        py = pinyin(label.split()[0], style=Style.TONE)[0][0]
        first = min((k for k in b.timeline.keyframes if k.symbol and a <= k.time < c),
                    key=lambda k: k.time)
        if first.viseme == "closed":
            picks.append((round(first.time * b.fps), f"{py} ({py[0]})"))
        picks.append((round((a + c) / 2 * b.fps), py))
    fig, axes = plt.subplots(1, len(picks), figsize=(2.2 * len(picks), 2.6))
    for ax, (i, label) in zip(np.atleast_1d(axes), picks, strict=True):
        img = frames[i]
        h = img.shape[0]
        c = int(h * (1 - crop) / 2)
        ax.imshow(img[c:h - c // 2, c // 2:img.shape[1] - c // 2])
        ax.set_title(label, fontsize=11)
        ax.set_axis_off()
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)
    print(out)


if __name__ == "__main__":
    strip("你好世界，爸妈", "face", ROOT / "docs" / "talking_head_strip.png", 1.0)
    strip("啊木", "head", ROOT / "docs" / "talking_head_whole.png", 1.0)
