"""Real meshes from ../shared/meshes (skipped with a reason where that folder is absent).

Table 4.1 of the paper reproduced by ``paper=True``; the fold-free default on every
disk and face scan; every non-disk mesh refused with a one-line error.
"""

from __future__ import annotations

import warnings

import pytest

from bemap.cli import main
from bemap.io import read_mesh
from bemap.metrics import distortion_summary
from bemap.operators import count_folds
from bemap.parameterization import balanced_disk_map, equiareal_disk_map
from tests.conftest import SHARED_MESHES, shared_mesh

pytestmark = pytest.mark.slow

# Table 4.1: beta*, E_beta*, angle mean, area-ratio SD
TABLE_4_1 = {
    "chinese_lion": (0.2649, 0.0057, 4.5252, 0.7534),
    "stanford_bunny_65k": (0.3336, 0.0044, 5.4930, 1.0856),
    "human_brain": (0.2127, 0.0039, 4.3981, 2.3442),
    "left_hand": (0.3315, 0.0045, 4.9991, 1.5960),
}


def _names(folder: str) -> list[str]:
    path = SHARED_MESHES / folder
    return sorted(p.name for p in path.glob("*.ply")) if path.is_dir() else ["(absent)"]


@pytest.mark.parametrize("name", sorted(TABLE_4_1))
def test_paper_mode_reproduces_table_4_1(name):
    mesh = read_mesh(shared_mesh(f"disk/{name}.ply"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = balanced_disk_map(mesh, paper=True)
    beta, energy, angle_mean, area_sd = TABLE_4_1[name]
    s = distortion_summary(mesh, result.uv)
    assert abs(result.beta - beta) <= 0.005
    assert abs(s["angle_mean"] - angle_mean) <= 0.15
    assert abs(s["area_sd"] - area_sd) <= 0.01 * area_sd
    assert abs(result.energy - energy) <= 0.02 * energy
    assert 7 <= len(result.evaluations) <= 12


def test_bunny_equiareal_map_has_the_papers_six_folds_and_the_default_none():
    mesh = read_mesh(shared_mesh("disk/stanford_bunny_65k.ply"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        paper = equiareal_disk_map(mesh, paper=True)
        default = equiareal_disk_map(mesh)
    assert count_folds(paper.uv, mesh.faces) == 6
    assert count_folds(default.uv, mesh.faces) == 0


@pytest.mark.parametrize("folder, name", [("disk", n) for n in _names("disk")]
                         + [("faces_scans", n) for n in _names("faces_scans")])
def test_default_balanced_map_is_fold_free(folder, name, tmp_path, capsys):
    path = shared_mesh(f"{folder}/{name}")
    out = tmp_path / "uv.npy"
    assert main(["param", str(path), "-o", str(out), "--json", "-q"]) == 0
    import json

    report = json.loads(capsys.readouterr().out)
    assert report["folds"] == 0
    assert report["boundary_radius_min"] == pytest.approx(1.0)
    assert out.is_file()


@pytest.mark.parametrize("folder, name", [(f, n) for f in ("holes", "closed", "faces_sfm",
                                                           "faces_ict") for n in _names(f)])
def test_non_disks_are_refused_with_one_line(folder, name, tmp_path, capsys):
    path = shared_mesh(f"{folder}/{name}")
    out = tmp_path / "uv.obj"
    assert main(["param", str(path), "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    expected = "closed" if folder == "closed" else "expected one boundary loop"
    assert err.startswith("bemap param: error: ") and expected in err
    assert not out.exists()


@pytest.mark.parametrize("name", sorted(TABLE_4_1))
def test_default_mode_agrees_with_paper_mode(name):
    """The default's looser search tolerances keep beta* within 0.02, metrics within 2 %."""
    mesh = read_mesh(shared_mesh(f"disk/{name}.ply"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        paper = balanced_disk_map(mesh, paper=True)
        default = balanced_disk_map(mesh)
    p, d = distortion_summary(mesh, paper.uv), distortion_summary(mesh, default.uv)
    assert abs(default.beta - paper.beta) <= 0.02
    assert d["angle_mean"] == pytest.approx(p["angle_mean"], rel=0.02)
    assert d["area_sd"] == pytest.approx(p["area_sd"], rel=0.02)
    assert d["folds"] == 0


@pytest.mark.parametrize("folder, name", [(f, n) for f in ("holes", "faces_sfm", "faces_ict")
                                          for n in _names(f)])
def test_fill_holes_makes_every_holed_mesh_a_fold_free_disk(folder, name, tmp_path, capsys):
    import json

    path = shared_mesh(f"{folder}/{name}")
    out = tmp_path / "uv.npy"
    assert main(["param", str(path), "-o", str(out), "--fill-holes", "--json", "-q"]) == 0
    report = json.loads(capsys.readouterr().out)
    mesh = read_mesh(path)
    assert report["folds"] == 0 and report["n_vertices"] == mesh.n_vertices
    assert report["added_vertices"] > 0 and len(report["filled_loops"]) >= 1
