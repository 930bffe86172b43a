"""Broadcast timing (a benchmark): a 20-character line with the built-in face set.

Runs ``bemap broadcast`` twice in fresh processes (cold, then again) and prints the
wall times, the video length and the peak memory; the MP4 and SRT are left in
``bench/out/`` to look at.

    python bench/broadcast.py
"""

from __future__ import annotations

from pathlib import Path

from _child import run_bemap

LINE = "白日依山尽，黄河入海流。欲穷千里目，更上一层楼。"


def main() -> int:
    out = Path(__file__).parent / "out"
    out.mkdir(parents=True, exist_ok=True)
    rows = ["| run | wall s | frames | video s | size | peak MiB |",
            "|---|---:|---:|---:|---|---:|"]
    for run in ("first (cold)", "second"):
        rc, rep, err, wall = run_bemap(["broadcast", LINE, "-o", str(out / "broadcast.mp4")])
        if rc != 0:
            raise SystemExit(err)
        rows.append(f"| {run} | {wall:.1f} | {rep['frames']} | {rep['seconds_of_video']:.1f} | "
                    f"640x640 | {rep.get('peak_mib', float('nan')):.0f} |")
    print(f"{LINE} ({len([c for c in LINE if '一' <= c <= '鿿'])} characters)\n")
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
