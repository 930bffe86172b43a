"""Make docs/morph_frames.png: chy_1 -> chy_6 (../shared/meshes/faces_scans), frames 0, 3, 5, 7
and 10 of 11, through `bemap morph` (its mouth cut by default) and ffmpeg.

    python tools/make_morph_frames.py [OUT.png]
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCANS = ROOT.parent / "shared" / "meshes" / "faces_scans"


def main(out: Path) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([sys.executable, "-m", "bemap", "morph", str(SCANS / "chy_1.ply"),
                        str(SCANS / "chy_6.ply"), "--landmarks",
                        str(SCANS / "face_scan_landmarks.json"), "-o", tmp, "--frames", "11",
                        "--vertices", "20000", "--no-frames", "--mp4", "-q"], check=True)
        pick = "+".join(f"eq(n\\,{i})" for i in (0, 3, 5, 7, 10))
        subprocess.run(["ffmpeg", "-loglevel", "error", "-y", "-i", f"{tmp}/morph.mp4", "-vf",
                        f"select='{pick}',crop=360:400:140:40,tile=5x1", "-frames:v", "1",
                        str(out)], check=True)


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs" / "morph_frames.png")
