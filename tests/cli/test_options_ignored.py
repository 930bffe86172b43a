"""Options that would be ignored or misread are usage errors (exit 2), before any work."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bemap.cli import main
from bemap.io import write_mesh
from bemap.shapes import bumpy_cap


@pytest.fixture
def cap_file(tmp_path):
    write_mesh(tmp_path / "cap.ply", bumpy_cap(6))
    return tmp_path / "cap.ply"


@pytest.mark.parametrize("suffix", [".npy", ".csv", ".obj"])
def test_double_needs_a_ply_output(tmp_path, cap_file, capsys, suffix):
    code = main(["param", str(cap_file), "-o", str(tmp_path / f"m{suffix}"), "--double"])
    assert code == 2 and "--double writes a PLY" in capsys.readouterr().err
    assert not (tmp_path / f"m{suffix}").exists()


def test_double_with_a_ply_output_is_fine(tmp_path, cap_file):
    assert main(["param", str(cap_file), "-o", str(tmp_path / "m.ply"), "--double", "-q"]) == 0


def _morph_inputs(tmp_path, n_points: int):
    a, b = bumpy_cap(8, rng=1), bumpy_cap(8, rng=2)
    write_mesh(tmp_path / "a.ply", a)
    write_mesh(tmp_path / "b.ply", b)
    interior = np.flatnonzero(~a.boundary_mask)[:n_points].tolist()
    (tmp_path / "lm.json").write_text(json.dumps({"a": interior, "b": interior}))
    return [str(tmp_path / "a.ply"), str(tmp_path / "b.ply"), "--landmarks",
            str(tmp_path / "lm.json"), "-o", str(tmp_path / "out")]


def test_morph_size_needs_mp4(tmp_path, capsys):
    code = main(["morph", *_morph_inputs(tmp_path, 8), "--size", "320x240"])
    assert code == 2 and "goes with --mp4" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_morph_double_needs_ply_frames(tmp_path, capsys):
    code = main(["morph", *_morph_inputs(tmp_path, 8), "--format", "obj", "--double"])
    assert code == 2 and "--double writes PLY frames" in capsys.readouterr().err


@pytest.mark.parametrize("layout, points, hint", [("ibug51", 68, "use --mouth ibug68"),
                                                  ("ibug68", 51, "use --mouth ibug51"),
                                                  ("ibug51", 60, "")])
def test_morph_mouth_layout_must_match_the_list(tmp_path, capsys, layout, points, hint):
    """The defect: --mouth ibug51 took a 68-point list and cut the wrong contour."""
    code = main(["morph", *_morph_inputs(tmp_path, points), "--mouth", layout])
    err = capsys.readouterr().err
    assert code == 2 and f"list has {points} points" in err and hint in err
