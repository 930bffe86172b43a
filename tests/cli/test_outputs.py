"""Outputs that would overwrite an input or each other, and options that would be ignored,
are refused before any work (exit 2 for a usage error, 1 for a file that cannot be written)."""

from __future__ import annotations

from bemap.cli import main
from bemap.io import write_mesh
from bemap.shapes import bumpy_cap


def test_plot_and_texture_on_one_file_are_refused(tmp_path, capsys):
    write_mesh(tmp_path / "cap.ply", bumpy_cap(5))
    same = tmp_path / "same.png"
    code = main(["param", str(tmp_path / "cap.ply"), "-o", str(tmp_path / "m.obj"),
                 "--plot", str(same), "--texture", str(same)])
    err = capsys.readouterr().err
    assert code == 2 and "--plot and --texture both write" in err.replace("--texture and --plot",
                                                                         "--plot and --texture")
    assert not same.exists() and not (tmp_path / "m.obj").exists()


def test_broadcast_text_and_text_file_together_are_refused(tmp_path, capsys):
    (tmp_path / "t.txt").write_text("你好", encoding="utf-8")
    code = main(["broadcast", "世界", "--text-file", str(tmp_path / "t.txt"), "-o",
                 str(tmp_path / "v.mp4")])
    assert code == 2 and "not both" in capsys.readouterr().err
    assert not (tmp_path / "v.mp4").exists()


def test_head_landmarks_without_a_head_are_refused(tmp_path, capsys):
    (tmp_path / "lm.json").write_text("{}")
    code = main(["broadcast", "你好", "-o", str(tmp_path / "v.mp4"), "--head-landmarks",
                 str(tmp_path / "lm.json")])
    assert code == 2 and "--head-landmarks goes with --head" in capsys.readouterr().err


def test_subtitles_beside_the_video_may_not_overwrite_the_text_file(tmp_path, capsys):
    text = tmp_path / "v.srt"
    text.write_text("你好", encoding="utf-8")
    code = main(["broadcast", "--text-file", str(text), "-o", str(tmp_path / "v.mp4")])
    assert code == 1 and "would overwrite it" in capsys.readouterr().err
    assert text.read_text(encoding="utf-8") == "你好"
    assert not (tmp_path / "v.mp4").exists()


def test_a_glb_may_not_overwrite_the_text_file(tmp_path, capsys):
    text = tmp_path / "t.glb"
    text.write_text("你好", encoding="utf-8")
    code = main(["broadcast", "--text-file", str(text), "-o", str(tmp_path / "v.mp4"),
                 "--glb", str(text)])
    assert code == 1 and "overwrite your data" in capsys.readouterr().err
    assert text.read_text(encoding="utf-8") == "你好"


def test_param_says_what_plot_and_texture_cost(tmp_path, capsys):
    """The defect: --plot maps the mesh with all three methods while the summary quoted the
    one map's seconds (7.5 s against 70 s of wall time under load)."""
    import json

    write_mesh(tmp_path / "cap.ply", bumpy_cap(5))
    assert main(["param", str(tmp_path / "cap.ply"), "-o", str(tmp_path / "m.obj"), "--plot",
                 str(tmp_path / "p.png")]) == 0
    line = capsys.readouterr().out
    assert "--plot mapped it with the other two methods too" in line and "s in all" in line
    assert main(["param", str(tmp_path / "cap.ply"), "-o", str(tmp_path / "m.obj"), "--plot",
                 str(tmp_path / "p.png"), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["plot_seconds"] > 0 and report["texture_seconds"] is None
    assert report["wall_seconds"] >= report["plot_seconds"] + report["seconds"]


def test_a_map_suffix_on_a_mesh_command_says_which_command_writes_maps(tmp_path, capsys):
    write_mesh(tmp_path / "cap.ply", bumpy_cap(5))
    code = main(["remesh", str(tmp_path / "cap.ply"), "-o", str(tmp_path / "r.npy")])
    err = capsys.readouterr().err
    assert code == 1 and "use one of .obj" in err and "what `bemap param` writes" in err
