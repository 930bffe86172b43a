"""Run one ``bemap`` command in a fresh process: its JSON report, peak memory and wall time."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

CHILD = r"""
import io, json, sys, contextlib
from bemap.cli import main
buf = io.StringIO()
with contextlib.redirect_stdout(buf):
    rc = main([*sys.argv[1:], "--json", "-q"])
out = buf.getvalue().strip()
rep = json.loads(out.splitlines()[-1]) if out else {}
for line in open("/proc/self/status"):
    if line.startswith("VmHWM:"):
        rep["peak_mib"] = int(line.split()[1]) / 1024
print(json.dumps(rep))
sys.exit(rc)
"""


def run_bemap(argv: list[str]) -> tuple[int, dict[str, Any], str, float]:
    """``bemap ARGV --json -q``: exit code, report (with ``peak_mib``), stderr, wall seconds."""
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-c", CHILD, *argv], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    lines = res.stdout.strip().splitlines()
    report = json.loads(lines[-1]) if lines else {}
    return res.returncode, report, res.stderr, wall


def write_table(rows: list[str], out: Path) -> None:
    """Write the Markdown table `rows` to `out` (its folder created) and print it."""
    text = "\n".join(rows) + "\n"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    print(text)
