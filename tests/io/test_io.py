from __future__ import annotations

import numpy as np
import pytest

from bemap.errors import InvalidMeshArrayError, MeshIOError
from bemap.io import atomic_path, read_mesh, read_uv, write_map, write_mesh
from bemap.shapes import bumpy_cap


@pytest.fixture
def cap():
    return bumpy_cap(5)


@pytest.mark.parametrize("suffix, options, atol", [
    (".obj", {}, 1e-12), (".off", {}, 1e-12),
    (".ply", {"double": True}, 1e-12),
    (".ply", {}, 1e-7),                      # float32 by default: what WebGL takes
])
def test_round_trip_keeps_vertex_order(tmp_path, cap, suffix, options, atol):
    path = tmp_path / f"m{suffix}"
    write_mesh(path, cap, **options)
    back = read_mesh(path)
    assert np.array_equal(back.faces, cap.faces)
    assert np.allclose(back.vertices, cap.vertices, rtol=0, atol=atol)
    if suffix == ".ply" and not options:
        assert not np.allclose(back.vertices, cap.vertices, rtol=0, atol=1e-12)  # float32


def test_stl_round_trip_keeps_geometry(tmp_path, cap):
    write_mesh(tmp_path / "m.stl", cap)
    back = read_mesh(tmp_path / "m.stl")
    assert back.n_vertices == cap.n_vertices and back.n_faces == cap.n_faces
    assert np.allclose(np.sort(back.vertices, axis=0), np.sort(cap.vertices, axis=0), atol=1e-5)


def test_ascii_ply_and_obj_with_slashes(tmp_path):
    (tmp_path / "a.ply").write_text(
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
        "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
    assert read_mesh(tmp_path / "a.ply").n_faces == 1
    (tmp_path / "a.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\n")
    assert read_mesh(tmp_path / "a.obj").faces.tolist() == [[0, 1, 2]]


@pytest.mark.parametrize("suffix", [".obj", ".ply", ".npy", ".csv"])
def test_map_round_trip(tmp_path, cap, suffix):
    uv = np.random.default_rng(0).normal(size=(cap.n_vertices, 2))
    write_map(tmp_path / f"u{suffix}", cap, uv)
    atol = 1e-6 if suffix == ".ply" else 1e-14      # PLY is float32 unless double=True
    assert np.allclose(read_uv(tmp_path / f"u{suffix}", n_vertices=cap.n_vertices), uv,
                       rtol=0, atol=atol)


def test_obj_references_vt_per_face_corner(tmp_path, cap):
    write_map(tmp_path / "u.obj", cap, cap.vertices[:, :2])
    lines = (tmp_path / "u.obj").read_text().splitlines()
    assert sum(ln.startswith("vt ") for ln in lines) == cap.n_vertices
    a, b, c = cap.faces[0] + 1
    assert f"f {a}/{a} {b}/{b} {c}/{c}" in lines


def test_flat_disk_mesh(tmp_path, cap):
    uv = cap.vertices[:, :2]
    write_map(tmp_path / "d.ply", cap, uv, flat=True)
    flat = read_mesh(tmp_path / "d.ply")
    assert np.allclose(flat.vertices[:, 2], 0.0) and np.allclose(flat.vertices[:, :2], uv)


def test_errors(tmp_path, cap):
    with pytest.raises(MeshIOError, match="no such file"):
        read_mesh(tmp_path / "missing.ply")
    with pytest.raises(MeshIOError, match="unknown mesh suffix"):
        read_mesh(tmp_path / "x.xyz")
    (tmp_path / "broken.ply").write_bytes(b"ply\nformat binary_little_endian 1.0\ngarbage")
    with pytest.raises(MeshIOError, match="malformed PLY"):
        read_mesh(tmp_path / "broken.ply")
    (tmp_path / "quad.obj").write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n")
    with pytest.raises(MeshIOError, match="triangles only"):
        read_mesh(tmp_path / "quad.obj", polygons="refuse")
    (tmp_path / "nan.obj").write_text("v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n")
    with pytest.raises(InvalidMeshArrayError, match="NaN"):
        read_mesh(tmp_path / "nan.obj")
    with pytest.raises(MeshIOError, match="does not exist"):
        write_mesh(tmp_path / "no" / "m.obj", cap)
    write_map(tmp_path / "u.npy", cap, np.zeros((cap.n_vertices, 2)))
    with pytest.raises(MeshIOError, match="expected 3 map rows"):
        read_uv(tmp_path / "u.npy", n_vertices=3)


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "out.obj"
    target.write_text("old")
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("boom")
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.obj"]
