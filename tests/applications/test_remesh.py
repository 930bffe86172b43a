"""Remeshing through the disk map (Section 5.1)."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from bemap.applications import disk_lattice, locate_points, remesh, remesh_quality
from bemap.cli import main
from bemap.errors import InvalidMeshArrayError
from bemap.io import read_mesh, write_mesh
from bemap.mesh import TriMesh, require_disk
from bemap.mesh.topology import boundary_loops
from bemap.metrics import triangle_quality
from bemap.operators.geometry import corner_angles
from bemap.parameterization import balanced_disk_map, conformal_disk_map, equiareal_disk_map
from bemap.shapes import bumpy_cap, hemisphere, planar_disk
from tests.conftest import shared_mesh


def _quiet(f, *a, **k):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return f(*a, **k)


@pytest.mark.parametrize("n", [50, 1000, 20000])
def test_the_papers_lattice_is_equilateral_and_inside(n):
    P, T = disk_lattice(n)
    assert 0.8 * n < len(P) < 1.1 * n
    assert (np.linalg.norm(P, axis=1) < 1).all()
    _, qr = triangle_quality(np.column_stack([P, np.zeros(len(P))]), T)
    assert qr.max() < 1e-9
    a = P[T[:, 1]] - P[T[:, 0]]
    b = P[T[:, 2]] - P[T[:, 0]]
    assert (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0] > 0).all()  # counter-clockwise


def test_locate_points_recovers_positions_and_rejects_outside():
    mesh = planar_disk(8, jitter=0.2)
    uv = mesh.vertices[:, :2]
    rng = np.random.default_rng(0)
    Q = rng.uniform(-0.6, 0.6, (500, 2))
    Q = np.vstack([Q, [[1.5, 0.0], [0.0, -2.0]]])
    tri, bary = locate_points(uv, mesh.faces, Q)
    assert (tri[:-2] >= 0).all() and (tri[-2:] == -1).all()
    back = np.einsum("kc,kcd->kd", bary[:-2], uv[mesh.faces[tri[:-2]]])
    assert np.allclose(back, Q[:-2])
    assert (bary[:-2] >= -1e-12).all()


def test_locate_points_refuses_a_folded_map():
    mesh = planar_disk(5)
    uv = mesh.vertices[:, :2].copy()
    uv[0] = [0.9, 0.0]  # drag the centre over its neighbours
    with pytest.raises(InvalidMeshArrayError, match="fold-free"):
        locate_points(uv, mesh.faces, np.zeros((1, 2)))


def test_remesh_of_a_hemisphere_lies_on_the_sphere_and_is_a_disk():
    sphere = hemisphere(16)
    r = remesh(_quiet(balanced_disk_map, sphere), n_vertices=1500)
    radius = np.linalg.norm(r.mesh.vertices, axis=1)
    h = np.sqrt(4 * np.pi / sphere.n_faces)  # about the input edge length
    assert np.abs(radius - 1).max() < h * h  # chord sagitta of the input triangles
    require_disk(r.mesh)
    assert np.allclose(np.einsum("kc,kcd->kd", r.barycentric,
                                 sphere.vertices[sphere.faces[r.source_faces]]), r.mesh.vertices)


def test_balanced_remesh_has_better_triangles_than_the_equiareal_one():
    cap = bumpy_cap(20)
    qb = remesh_quality(remesh(_quiet(balanced_disk_map, cap)).mesh)
    qe = remesh_quality(remesh(_quiet(equiareal_disk_map, cap)).mesh)
    qc = remesh_quality(remesh(conformal_disk_map(cap)).mesh)
    assert qc["quality_rel_mean"] < qb["quality_rel_mean"] < qe["quality_rel_mean"]
    assert qe["area_cv"] < qb["area_cv"] < qc["area_cv"]  # and the converse for sampling


def test_remesh_cli(tmp_path, capsys):
    path = tmp_path / "cap.ply"
    write_mesh(path, bumpy_cap(10))
    out, png = tmp_path / "re.obj", tmp_path / "hist.png"
    assert main(["remesh", str(path), "-o", str(out), "--vertices", "400", "--plot", str(png),
                 "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert {"raw", "remesh", "compare", "method", "beta"} <= set(rep)
    assert set(rep["compare"]) == {"conformal", "equiareal"} and rep["method"] == "balanced"
    assert rep["compare"]["conformal"]["beta"] == 0.0 and rep["compare"]["equiareal"]["beta"] == 1
    assert main(["remesh", str(path), "-o", str(out), "--vertices", "400", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["compare"] == {} and rep["rim"] == "lattice"  # the same keys every run
    assert main(["remesh", str(path), "-o", str(out), "--vertices", "400", "--rim", "circle",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["rim"] == "circle"
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert 300 < read_mesh(out).n_vertices < 450
    assert main(["remesh", str(path), "-o", str(tmp_path / "x.txt")]) == 1


@pytest.mark.slow
def test_lion_balanced_remesh_beats_raw_and_equiareal():
    """The paper's claim (Section 5.1): beta* remeshing improves triangle quality."""
    mesh = read_mesh(shared_mesh("disk/chinese_lion.ply"))
    raw = remesh_quality(mesh)
    qb = remesh_quality(remesh(_quiet(balanced_disk_map, mesh)).mesh)
    qe = remesh_quality(remesh(_quiet(equiareal_disk_map, mesh)).mesh)
    assert qb["quality_rel_mean"] < 0.6 * raw["quality_rel_mean"]
    assert qb["quality_rel_mean"] < 0.6 * qe["quality_rel_mean"]


@pytest.mark.parametrize("n", [7, 30, 1000, 20000, 200000])
def test_the_circle_rim_lattice_is_a_disk_whose_outline_is_the_circle(n):
    """The circle rim: equilateral inside, a ring of points on the unit circle, a
    strip of fair triangles between (no sliver, no overlap: the areas add up to the
    inscribed polygon's)."""
    P, T = disk_lattice(n, rim="circle")
    mesh = TriMesh(np.column_stack([P, np.zeros(len(P))]), T)
    require_disk(mesh)
    rim = boundary_loops(mesh)[0]
    assert np.allclose(np.linalg.norm(P[rim], axis=1), 1.0)
    assert (np.linalg.norm(P, axis=1) <= 1.0 + 1e-12).all()
    a, b = P[T[:, 1]] - P[T[:, 0]], P[T[:, 2]] - P[T[:, 0]]
    area = 0.5 * (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
    assert (area > 0).all()
    ang = np.sort(np.arctan2(P[rim, 1], P[rim, 0]))
    polygon = 0.5 * np.sin(np.diff(np.r_[ang, ang[0] + 2 * np.pi])).sum()
    assert area.sum() == pytest.approx(polygon, rel=1e-12)
    if n >= 1000:
        assert 0.95 * n < len(P) < 1.1 * n
        assert np.degrees(corner_angles(mesh.vertices, T)).min() > 20.0
        _, qr = triangle_quality(mesh.vertices, T)
        assert np.median(qr) < 1e-9          # the lattice's equilateral triangles


def test_a_remesh_keeps_the_surfaces_outline():
    """The circle rim (morphs use it): every boundary vertex of the remesh lies on the
    surface's boundary polyline, so a planar disk's remesh covers it all (the paper's
    clipped lattice falls short by a staircase)."""
    from bemap.operators.geometry import face_areas

    mesh = planar_disk(12, jitter=0.2)
    g = conformal_disk_map(mesh)
    area = face_areas(mesh.vertices, mesh.faces).sum()
    r = remesh(g, n_vertices=2000, rim="circle")
    rim = boundary_loops(r.mesh)[0]
    B = mesh.vertices[boundary_loops(mesh)[0]]
    seg_a, seg_b = B, np.roll(B, -1, axis=0)
    X = r.mesh.vertices[rim]
    t = np.clip(np.einsum("psd,sd->ps", X[:, None] - seg_a[None], seg_b - seg_a)
                / np.einsum("sd,sd->s", seg_b - seg_a, seg_b - seg_a), 0, 1)
    d = np.linalg.norm(X[:, None] - (seg_a[None] + t[..., None] * (seg_b - seg_a)[None]), axis=2)
    assert d.min(axis=1).max() < 1e-8
    covered = face_areas(r.mesh.vertices, r.mesh.faces).sum()
    paper = remesh(g, n_vertices=2000).mesh
    staircase = face_areas(paper.vertices, paper.faces).sum()
    assert covered == pytest.approx(area, rel=2e-3)
    assert staircase < area * 0.99
