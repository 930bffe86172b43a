"""Every command of the README's command-line block runs as written, in order, in an empty
folder, and the Python block runs too (issue 21: the examples used files a clone lacks)."""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def _block(heading: str, lang: str) -> str:
    text = README.read_text(encoding="utf-8")
    section = text[text.index(f"## {heading}"):]
    m = re.search(rf"```{lang}\n(.*?)```", section, re.S)
    assert m, f"no {lang} block under {heading}"
    return m.group(1)


def _commands() -> list[list[str]]:
    out = []
    for line in _block("Command line", "bash").splitlines():
        argv = shlex.split(line, comments=True)
        if argv:
            assert argv[0] == "bemap", line
            out.append(argv)
    return out


def _needs(argv: list[str]) -> str | None:
    """Why a README line cannot run here (a tool CI installs), or None."""
    if "--audio" in argv and shutil.which("espeak-ng") is None:
        return "espeak-ng is not installed here (.ci/run installs it)"
    return None


def test_the_readme_command_block_runs_as_written(tmp_path):
    env = dict(os.environ, BEMAP_CACHE=str(tmp_path / "cache"), MPLBACKEND="Agg")
    skipped = []
    for argv in _commands():
        why = _needs(argv)
        if why:
            skipped.append(f"{' '.join(argv)}: {why}")
            continue
        out = subprocess.run([sys.executable, "-m", "bemap", *argv[1:]], cwd=tmp_path, env=env,
                             capture_output=True, text=True, timeout=600)
        assert out.returncode == 0, f"{' '.join(argv)} -> {out.returncode}: {out.stderr[-800:]}"
    for name in ("lion.obj", "lion.png", "lion_uv.ply", "check.png", "lion_remesh.ply",
                 "open_on_neutral.ply", "morph/morph.mp4", "fused.ply"):
        assert (tmp_path / name).is_file(), name
    if skipped:
        pytest.skip("; ".join(skipped))


def test_the_readme_python_block_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    exec(compile(_block("Python", "python"), "README.md", "exec"), {})
    assert (tmp_path / "lion.obj").is_file()
