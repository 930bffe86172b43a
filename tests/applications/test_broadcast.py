"""The broadcast pipeline end to end on bemap's own face set, checked frame by frame."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("pypinyin")
pytest.importorskip("pyvista")
imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")

from bemap.applications.broadcast import (  # noqa: E402
    ARTICULATION,
    broadcast,
    builtin_face_set,
    face_surface,
)
from bemap.cli import main  # noqa: E402
from bemap.mesh import require_disk  # noqa: E402


def test_face_set_meshes_are_independent_disks_with_landmarks():
    fs = builtin_face_set(rings=14)
    assert set(fs) == set(ARTICULATION)
    counts = {f.mesh.n_vertices for f in fs.values()}
    assert len(counts) == len(fs)  # every viseme meshed on its own
    for f in fs.values():
        require_disk(f.mesh)
        assert np.unique(f.landmarks).size == f.landmarks.size
    open_, neutral = face_surface("open", rings=14), face_surface("neutral", rings=14)
    chin = open_.landmarks[16]
    assert open_.mesh.vertices[chin, 1] < neutral.mesh.vertices[neutral.landmarks[16], 1] - 0.01
    with pytest.raises(ValueError, match="unknown viseme"):
        face_surface("whistle")


@pytest.fixture(scope="module")
def small_broadcast(tmp_path_factory):
    out = tmp_path_factory.mktemp("bc") / "ba_yi.mp4"
    b = broadcast("八，衣", out, fps=10, size=(160, 160), face_set=builtin_face_set(rings=16),
                  n_vertices=1200)
    return out, b


def test_video_has_the_timeline_length_and_size(small_broadcast):
    out, b = small_broadcast
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    frames = [np.frombuffer(f, np.uint8).reshape(160, 160, 3) for f in reader]
    assert meta["size"] == (160, 160)
    assert len(frames) == len(b.frames) == int(np.ceil(b.timeline.duration * 10))
    srt = out.with_suffix(".srt").read_text(encoding="utf-8")
    assert "八 ㄅㄚ" in srt and "衣 ㄧ" in srt
    a = frames[int(b.timeline.cues[0][0] * 10) + 2].astype(int)
    c = frames[int(b.timeline.cues[1][0] * 10) + 2].astype(int)
    assert np.abs(a - c).max() > 30  # the picture changes between 八 (open) and 衣 (spread)


def test_mouth_moves_between_visemes_and_rests_in_the_pause(small_broadcast):
    _, b = small_broadcast
    X = b.frames
    mouth = np.linalg.norm(X[0][:, :2] - [0.0, -0.52], axis=1) < 0.2
    t = np.arange(len(X)) / b.fps
    motion = np.abs(np.diff(X[:, mouth], axis=0)).max(axis=(1, 2))
    (s0, e0, _), (s1, _, _) = b.timeline.cues
    in_syllable = (t[1:] > s0) & (t[1:] < e0)
    assert motion[in_syllable].max() > 0.01
    # the line starts at rest, and the pause rests the mouth: a frame of it is that surface
    pause = (t > e0) & (t < s1)
    rest = np.abs(X[pause] - X[0]).max(axis=(1, 2))
    assert pause.any() and rest.min() < 1e-9
    assert np.abs(X[-1] - X[0]).max() < 1e-9


def test_broadcast_cli_errors_leave_no_video(tmp_path, capsys):
    out = tmp_path / "x.mp4"
    assert main(["broadcast", "hello", "-o", str(out)]) == 1
    assert "cannot read 'h'" in capsys.readouterr().err
    assert main(["broadcast", "。。", "-o", str(out)]) == 1
    assert "no Chinese" in capsys.readouterr().err
    assert main(["broadcast", "好", "-o", str(tmp_path / "x.avi")]) == 1
    assert not out.exists() and list(tmp_path.iterdir()) == []
    assert main(["broadcast", "好", "-o", str(out), "--size", "big"]) == 2


def test_broadcast_cli_writes_video_and_subtitles(tmp_path, capsys):
    out = tmp_path / "hao.mp4"
    assert main(["broadcast", "好", "-o", str(out), "--fps", "8", "--size", "96x96",
                 "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["syllables"] == 1 and out.stat().st_size > 1000
    assert rep["subtitles"] == "srt" and out.with_suffix(".srt").is_file()
    # the built-in head's mesh is fixed: --vertices belongs to a scanned face set
    assert main(["broadcast", "好", "-o", str(out), "--vertices", "800"]) == 2


def _streams(path):
    import subprocess

    r = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-i", str(path)], capture_output=True,
                       text=True)
    return [ln for ln in r.stderr.splitlines() if "Stream #" in ln]


def test_audio_is_spoken_and_muxed_where_a_synthesizer_exists(tmp_path, capsys):
    from bemap.applications.broadcast.audio import find_synthesizer

    out = tmp_path / "a.mp4"
    argv = ["broadcast", "你好。", "-o", str(out), "--audio", "--fps", "8", "--size", "96x96",
            "-q"]
    if find_synthesizer() is None:
        assert main(argv) == 0
        assert "silent" in capsys.readouterr().err
        assert not any("Audio" in s for s in _streams(out))
        pytest.skip("no espeak-ng here: checked the silent fallback only")
    assert main(argv) == 0
    streams = _streams(out)
    assert any("Audio" in s for s in streams) and any("Video" in s for s in streams)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.mp4", "a.srt"]
