"""Landmark registration through the disk maps (Section 5.2)."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from bemap.applications import (
    Landmarks,
    boundary_landmark_map,
    read_landmarks,
    register_landmarks,
)
from bemap.cli import main
from bemap.errors import LandmarkError, MeshIOError
from bemap.io import read_mesh, write_mesh
from bemap.mesh import require_disk
from bemap.metrics import folded_faces
from bemap.shapes import bumpy_cap
from tests.conftest import shared_mesh


@pytest.fixture(scope="module")
def pair():
    """Two triangulations (different jitter and resolution) of one bumpy surface."""
    return bumpy_cap(12, jitter=0.25, rng=1), bumpy_cap(14, jitter=0.25, rng=2)


def _nearest(mesh, points):
    d = ((mesh.vertices[None, :, :] - points[:, None, :]) ** 2).sum(-1)
    return np.argmin(d, axis=1)


def _same_points(a, b, k=12, seed=0):
    """Landmark pairs: interior vertices of a and their nearest vertices on b."""
    rng = np.random.default_rng(seed)
    inner = np.flatnonzero(np.linalg.norm(a.vertices[:, :2], axis=1) < 0.7)
    src = rng.choice(inner, k, replace=False)
    return src, _nearest(b, a.vertices[src])


def test_registration_recovers_the_identity_between_two_triangulations(pair):
    a, b = pair
    src, tgt = _same_points(a, b)
    reg = register_landmarks(a, b, Landmarks(src, tgt))
    diag = reg.info["target_diagonal"]
    err = np.linalg.norm(reg.mesh.vertices - a.vertices, axis=1) / diag
    assert reg.info["folds"] == 0
    assert reg.info["interior_residual_max"] < 5e-3   # the paper's schedule: 50 steps
    assert err.mean() < 0.01  # phi is close to the true (identity) correspondence


def test_boundary_landmarks_are_matched_exactly(pair):
    a, b = pair
    sa, sb = require_disk(a), require_disk(b)
    src_b = sa[:: max(1, len(sa) // 6)][:6]
    tgt_b = sb[_nearest_on(b, sb, a.vertices[src_b])]
    src, tgt = _same_points(a, b, k=6, seed=3)
    reg = register_landmarks(a, b, Landmarks(src, tgt, src_b, tgt_b))
    assert reg.info["boundary_residual_max"] < 1e-8
    assert folded_faces(a, reg.h).size == 0


def _nearest_on(mesh, pool, points):
    d = ((mesh.vertices[pool][None, :, :] - points[:, None, :]) ** 2).sum(-1)
    return np.argmin(d, axis=1)


def test_boundary_map_is_piecewise_linear_and_checks_order():
    theta = np.linspace(0, 2 * np.pi, 9)[:-1]
    out = boundary_landmark_map(theta, np.array([0.0, np.pi]), np.array([0.5, np.pi + 0.5]))
    assert np.allclose(out, theta + 0.5)
    with pytest.raises(LandmarkError, match="same cyclic order"):
        boundary_landmark_map(theta, np.array([0.0, 1.0, 2.0]), np.array([0.0, 2.0, 1.0]))


@pytest.mark.parametrize("lm, match", [
    (Landmarks(np.array([0, 0]), np.array([1, 2])), "distinct interior source"),
    (Landmarks(np.array([0]), np.array([1, 2])), "as many target"),
    (Landmarks(np.array([0]), np.array([0]), np.array([0]), np.array([0])), "on the boundary"),
])
def test_bad_landmarks(pair, lm, match):
    with pytest.raises(LandmarkError, match=match):
        register_landmarks(*pair, lm)


def test_landmark_files(tmp_path, pair):
    a, b = pair
    good = tmp_path / "lm.json"
    good.write_text(json.dumps({"interior": [[0, 0], [5, 7]]}))
    lm = read_landmarks(good, a, b)
    assert lm.interior_source.tolist() == [0, 5] and lm.interior_target.tolist() == [0, 7]
    pts = tmp_path / "pts.json"
    pts.write_text(json.dumps({"interior": {"source": [a.vertices[3].tolist()],
                                            "target": [b.vertices[9].tolist()]}}))
    lm = read_landmarks(pts, a, b)
    assert lm.interior_source.tolist() == [3] and lm.interior_target.tolist() == [9]
    sets = tmp_path / "sets.json"
    sets.write_text(json.dumps({"a": {"eyes": [1, 2]}, "b": {"eyes": [3, 4]}}))
    assert read_landmarks(sets, a, b, source_name="a", target_name="b").interior_target.tolist() \
        == [3, 4]
    with pytest.raises(LandmarkError, match="expected landmark sets"):
        read_landmarks(sets, a, b, source_name="x", target_name="b")
    (tmp_path / "bad.json").write_text(json.dumps({"interior": [[0, 10**6]]}))
    with pytest.raises(LandmarkError, match="out of range"):
        read_landmarks(tmp_path / "bad.json", a, b)
    (tmp_path / "broken.json").write_text("{not json")
    with pytest.raises(MeshIOError, match="not valid JSON"):
        read_landmarks(tmp_path / "broken.json", a, b)


def test_register_cli(tmp_path, pair, capsys):
    a, b = pair
    write_mesh(tmp_path / "a.ply", a)
    write_mesh(tmp_path / "b.ply", b)
    src, tgt = _same_points(a, b, k=5)
    (tmp_path / "lm.json").write_text(json.dumps({"interior": np.c_[src, tgt].tolist()}))
    out, png = tmp_path / "reg.obj", tmp_path / "reg.png"
    assert main(["register", str(tmp_path / "a.ply"), str(tmp_path / "b.ply"), "--landmarks",
                 str(tmp_path / "lm.json"), "-o", str(out), "--plot", str(png), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["folds"] == 0 and rep["interior_residual_max"] < 5e-3
    assert read_mesh(out).n_vertices == a.n_vertices and png.stat().st_size > 1000
    (tmp_path / "dup.json").write_text(json.dumps({"interior": [[1, 1], [1, 2]]}))
    assert main(["register", str(tmp_path / "a.ply"), str(tmp_path / "b.ply"), "--landmarks",
                 str(tmp_path / "dup.json"), "-o", str(tmp_path / "x.obj")]) == 1
    assert "distinct" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.parametrize("k", range(2, 9))
def test_face_scans_register_onto_chy_1(k):
    """Every chy_k onto chy_1: landmarks within 1 % of the diagonal, no fold."""
    root = "faces_scans"
    target = read_mesh(shared_mesh(f"{root}/chy_1.ply"))
    source = read_mesh(shared_mesh(f"{root}/chy_{k}.ply"))
    lm = read_landmarks(shared_mesh(f"{root}/face_scan_landmarks.json"), source, target,
                        source_name=f"chy_{k}", target_name="chy_1")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # chy_2's landmark on the boundary is reported
        reg = register_landmarks(source, target, lm)
    assert reg.info["folds"] == 0
    assert reg.info["interior_residual_max"] < 0.01
    assert reg.info["boundary_residual_max"] < 0.01


def test_register_cli_fills_holes_and_writes_the_source_vertices(tmp_path, pair, capsys):
    from bemap.mesh import TriMesh, remove_unreferenced

    a, b = pair
    centre = np.array([0.3, 0.2, 0.0])
    c = a.vertices[a.faces].mean(axis=1)
    c[:, 2] = 0.0
    holed = remove_unreferenced(TriMesh(a.vertices, a.faces[np.linalg.norm(c - centre, axis=1)
                                                             > 0.15])).mesh
    write_mesh(tmp_path / "a.ply", holed)
    write_mesh(tmp_path / "b.ply", b)
    (tmp_path / "lm.json").write_text(json.dumps({"interior": [[0, 0]]}))
    argv = ["register", str(tmp_path / "a.ply"), str(tmp_path / "b.ply"), "--landmarks",
            str(tmp_path / "lm.json"), "-o", str(tmp_path / "r.ply")]
    assert main(argv) == 1
    assert "--fill-holes" in capsys.readouterr().err
    assert main([*argv, "--fill-holes", "-q"]) == 0
    out = read_mesh(tmp_path / "r.ply")
    assert out.n_vertices == holed.n_vertices and np.array_equal(out.faces, holed.faces)


def test_the_disk_maps_warnings_are_passed_on_not_swallowed():
    """A planar disk's g(beta) is monotone (beta* at a bound): registration used to run its
    disk maps with every warning suppressed; now they are re-issued, naming which map, and
    listed in the report."""
    from bemap.applications.register import Landmarks
    from bemap.parameterization import BetaAtBoundWarning
    from bemap.shapes import planar_disk

    m = planar_disk(rings=8)
    interior = np.flatnonzero(~m.boundary_mask)[:4]
    with pytest.warns(BetaAtBoundWarning, match="the source disk map"):
        reg = register_landmarks(m, m, Landmarks(interior, interior))
    assert any("target disk map" in w and "bound" in w for w in reg.info["warnings"])


def test_exact_target_points_land_where_a_vertex_cannot():
    """Interior targets given as surface points (face, barycentric): the landmark lands on
    the point itself, not on the target vertex nearest it."""
    from bemap.shapes import bumpy_cap

    a, b = bumpy_cap(8, rng=1), bumpy_cap(9, rng=2)
    face = 40
    w = np.array([[0.2, 0.3, 0.5]])
    point = w @ b.vertices[b.faces[face]]
    nearest = int(np.argmin(np.linalg.norm(b.vertices - point, axis=1)))
    snapped = register_landmarks(a, b, Landmarks(np.array([5]), np.array([nearest])))
    exact = register_landmarks(a, b, Landmarks(np.array([5]), np.array([nearest]),
                                               interior_target_faces=np.array([face]),
                                               interior_target_barycentric=w))
    miss_snapped = np.linalg.norm(snapped.mesh.vertices[5] - point)
    miss_exact = np.linalg.norm(exact.mesh.vertices[5] - point)
    assert miss_exact < 0.5 * miss_snapped and exact.info["folds"] == 0
    # the reported residual is to the exact point, and smaller than the snapped one's
    assert exact.info["interior_residual_max"] < snapped.info["interior_residual_max"] + 1e-3
    assert exact.info["interior_residual_max"] == pytest.approx(
        miss_exact / exact.info["target_diagonal"], rel=1e-6)
    with pytest.raises(LandmarkError, match="together"):
        register_landmarks(a, b, Landmarks(np.array([5]), np.array([nearest]),
                                           interior_target_faces=np.array([face])))
    with pytest.raises(LandmarkError, match="sum to 1"):
        register_landmarks(a, b, Landmarks(np.array([5]), np.array([nearest]),
                                           interior_target_faces=np.array([face]),
                                           interior_target_barycentric=np.array([[0.5, 0.5,
                                                                                  0.5]])))


def test_point_landmarks_in_a_file_stay_exact_surface_points(tmp_path):
    from bemap.shapes import bumpy_cap

    a, b = bumpy_cap(8, rng=1), bumpy_cap(9, rng=2)
    w = np.array([0.2, 0.3, 0.5])
    point = w @ b.vertices[b.faces[40]]
    (tmp_path / "lm.json").write_text(json.dumps(
        {"a": {"landmarks": [5]}, "b": {"landmarks": [point.tolist()]}}))
    lm = read_landmarks(tmp_path / "lm.json", a, b, source_name="a", target_name="b")
    assert lm.interior_target_faces is not None
    np.testing.assert_allclose(lm.interior_target_values(b.vertices, b.faces)[0], point,
                               atol=1e-9)                      # the point itself, not a vertex
    assert np.linalg.norm(b.vertices[lm.interior_target[0]] - point) > 1e-4
    reg = register_landmarks(a, b, lm)
    assert reg.info["folds"] == 0
