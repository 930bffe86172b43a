"""Broadcast timing (a benchmark): a 20-character line with the built-in talking head.

Runs ``bemap broadcast`` in fresh processes: first with an empty cache folder and no
bytecode cache (a fresh install's first run), then again (warm), then with ``--head``
and with ``--audio``; prints the wall times, the video length and the peak memory. The
MP4s and SRTs are left in ``bench/out/`` to look at.

    python bench/broadcast.py
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from _child import run_bemap

LINE = "白日依山尽，黄河入海流。欲穷千里目，更上一层楼。"


def main() -> int:
    out = Path(__file__).parent / "out"
    out.mkdir(parents=True, exist_ok=True)
    rows = ["| run | wall s | frames | video s | size | peak MiB |",
            "|---|---:|---:|---:|---|---:|"]
    runs = [("first run (empty cache, no bytecode)", [], {"BEMAP_CACHE": tempfile.mkdtemp(),
                                                        "PYTHONDONTWRITEBYTECODE": "1"}),
            ("second run (warm)", [], {}), ("--head", ["--head"], {}),
            ("--audio", ["--audio"], {})]
    for name, extra, env in runs:
        saved = {k: os.environ.get(k) for k in env}
        os.environ.update(env)
        try:
            rc, rep, err, wall = run_bemap(["broadcast", LINE, "-o",
                                            str(out / f"broadcast{len(extra)}.mp4"), *extra])
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
        if rc != 0:
            raise SystemExit(err)
        rows.append(f"| {name} | {wall:.1f} | {rep['frames']} | {rep['seconds_of_video']:.1f} | "
                    f"640x640 | {rep.get('peak_mib', float('nan')):.0f} |")
    print(f"{LINE} ({len([c for c in LINE if '一' <= c <= '鿿'])} characters)\n")
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
