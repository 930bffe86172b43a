"""Scoring any map: per-corner (seamed) UVs island by island, matched to the mesh by position."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bemap.cli import main
from bemap.errors import InvalidMeshArrayError
from bemap.io import write_mesh
from bemap.mesh import TriMesh
from bemap.metrics import distortion_summary, match_corner_uv, score_corner_map
from bemap.parameterization import conformal_disk_map
from bemap.shapes import bumpy_cap
from tests.mesh.test_weld import split_by_groups


@pytest.fixture(scope="module")
def cap_map():
    cap = bumpy_cap(6)
    return cap, conformal_disk_map(cap).uv


def test_one_island_scores_as_the_per_vertex_map(cap_map):
    cap, uv = cap_map
    s = score_corner_map(cap, uv[cap.faces])
    ref = distortion_summary(cap, uv)
    assert s["n_islands"] == 1 and s["seam_vertices"] == 0
    for key in ("angle_mean", "angle_sd", "area_mean", "area_sd", "folds"):
        assert s[key] == pytest.approx(ref[key], rel=1e-12, abs=1e-12)


def test_islands_are_split_at_seams_and_scored_each(cap_map):
    """Cut the cap's map into two islands (the halves moved apart in UV): each half's
    angles are the whole map's on its faces; the area ratios renormalise per island."""
    cap, uv = cap_map
    left = cap.vertices[cap.faces].mean(axis=1)[:, 0] < 0
    C = uv[cap.faces].copy()
    C[left] += [3.0, 0.0]                        # a seam along x = 0
    s = score_corner_map(cap, C)
    assert s["n_islands"] == 2 and s["seam_vertices"] > 0
    assert sum(i["n_faces"] for i in s["islands"]) == cap.n_faces
    from bemap.metrics import angle_distortion
    whole = angle_distortion(cap, uv)
    means = sorted(i["angle_mean"] for i in s["islands"])
    assert means == pytest.approx(sorted([whole[left].mean(), whole[~left].mean()]))
    assert s["texel_density_sd"] == pytest.approx(
        np.sqrt(np.average([(i["texel_density"] - 1) ** 2 for i in s["islands"]],
                           weights=[i["surface_area"] for i in s["islands"]])))


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 1000), groups=st.integers(1, 8))
def test_a_map_matches_back_onto_any_split_of_its_mesh(cap_map, seed, groups):
    """Another tool's file of the same surface: split at seams, faces shuffled and
    rotated. Matched by position, its corner UVs land on the mesh's own corners."""
    cap, uv = cap_map
    rng = np.random.default_rng(seed)
    cut = split_by_groups(cap, rng.integers(0, groups, cap.n_faces))
    order = rng.permutation(cap.n_faces)
    roll = rng.integers(0, 3, cap.n_faces)
    idx = (np.arange(3)[None] + roll[:, None]) % 3
    F = np.take_along_axis(cut.faces[order], idx, axis=1)
    C = np.take_along_axis(uv[cap.faces][order], idx[:, :, None], axis=1)
    got, covered = match_corner_uv(cap, cut.vertices, F, C)
    assert covered.tolist() == list(range(cap.n_faces))
    assert np.array_equal(got, uv[cap.faces])


def test_a_map_of_another_mesh_is_refused(cap_map):
    cap, uv = cap_map
    moved = cap.vertices + np.array([0, 0, 1e-3])
    with pytest.raises(InvalidMeshArrayError, match=r"not .*first: face 0"):
        match_corner_uv(cap, moved, cap.faces, uv[cap.faces])


def test_corners_a_few_ulps_apart_are_one(cap_map):
    """Blender's PLY export gives a vertex's corners UVs that differ in the last float32
    bit where there is no seam: one island all the same."""
    cap, uv = cap_map
    C = uv[cap.faces].astype(np.float32)
    C[::2] = np.nextafter(C[::2], np.float32(2))
    assert score_corner_map(cap, C.astype(np.float64))["n_islands"] == 1


def _write_seamed_obj(path, mesh: TriMesh, C: np.ndarray) -> None:
    """An OBJ as Blender writes one: vt records per distinct UV, f v/vt corners."""
    flat = C.reshape(-1, 2)
    uniq, inv = np.unique(flat, axis=0, return_inverse=True)
    lines = [f"v {x:.17g} {y:.17g} {z:.17g}" for x, y, z in mesh.vertices]
    lines += [f"vt {s:.17g} {t:.17g}" for s, t in uniq]
    vt = inv.reshape(-1, 3) + 1
    for f, t in zip(mesh.faces + 1, vt, strict=True):
        lines.append("f " + " ".join(f"{a}/{b}" for a, b in zip(f, t, strict=True)))
    path.write_text("\n".join(lines) + "\n")


def test_metrics_scores_a_seamed_obj_and_bemaps_own_welded_map(tmp_path, capsys, cap_map):
    cap, uv = cap_map
    left = cap.vertices[cap.faces].mean(axis=1)[:, 0] < 0
    C = (uv[cap.faces] + 1) / 4
    C[left] += [0.5, 0.0]
    _write_seamed_obj(tmp_path / "seamed.obj", cap, C)
    assert main(["metrics", str(tmp_path / "seamed.obj"), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["n_islands"] == 2 and rep["folds"] == 0 and rep["faces_mapped"] == cap.n_faces
    # the same surface exported split at its seams (as Blender's PLY is), mapped by bemap
    # after a weld; the map scores against the split file it came from
    split = split_by_groups(cap, left.astype(int))
    write_mesh(tmp_path / "split.ply", split, double=True)
    assert main(["param", str(tmp_path / "split.ply"), "--weld", "-m", "conformal", "-o",
                 str(tmp_path / "m.obj"), "-q"]) == 0
    capsys.readouterr()
    assert main(["metrics", str(tmp_path / "split.ply"), "--uv", str(tmp_path / "m.obj"),
                 "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["n_islands"] == 1 and rep["folds"] == 0
    assert rep["angle_mean"] == pytest.approx(
        distortion_summary(cap, uv)["angle_mean"], rel=1e-6)
    assert main(["param", str(tmp_path / "split.ply"), "--weld", "-m", "conformal", "-o",
                 str(tmp_path / "m.npy"), "-q"]) == 0
    assert main(["metrics", str(tmp_path / "split.ply"), "--uv", str(tmp_path / "m.npy")]) == 1
    assert "pass --weld too" in capsys.readouterr().err
    assert main(["metrics", str(tmp_path / "split.ply"), "--weld", "--uv",
                 str(tmp_path / "m.npy")]) == 0
