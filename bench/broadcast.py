"""Broadcast timing (a benchmark): a 20-character line with the built-in face set.

Runs ``bemap broadcast`` twice in fresh processes (cold, then again) and prints the
wall times, the video length and the peak memory; the MP4 and SRT are left in
``bench/out/`` to look at.

    python bench/broadcast.py
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

LINE = "白日依山尽，黄河入海流。欲穷千里目，更上一层楼。"
CHILD = r"""
import io, json, sys, contextlib
from bemap.cli import main
buf = io.StringIO()
with contextlib.redirect_stdout(buf):
    rc = main(["broadcast", sys.argv[1], "-o", sys.argv[2], "--json", "-q"])
rep = json.loads(buf.getvalue())
for line in open("/proc/self/status"):
    if line.startswith("VmHWM:"):
        rep["peak_mib"] = int(line.split()[1]) / 1024
print(json.dumps(rep))
"""


def main() -> int:
    out = Path(__file__).parent / "out"
    out.mkdir(parents=True, exist_ok=True)
    rows = ["| run | wall s | frames | video s | size | peak MiB |",
            "|---|---:|---:|---:|---|---:|"]
    for run in ("first (cold)", "second"):
        t0 = time.perf_counter()
        res = subprocess.run([sys.executable, "-c", CHILD, LINE, str(out / "broadcast.mp4")],
                             check=True, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        rep = json.loads(res.stdout.strip().splitlines()[-1])
        rows.append(f"| {run} | {wall:.1f} | {rep['frames']} | {rep['seconds_of_video']:.1f} | "
                    f"640x640 | {rep.get('peak_mib', float('nan')):.0f} |")
    print(f"{LINE} ({len([c for c in LINE if '一' <= c <= '鿿'])} characters)\n")
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
