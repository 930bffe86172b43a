"""OBJ maps as other tools write them: ``vt`` records in their own order, paired by the faces."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bemap.errors import MeshIOError
from bemap.io import read_uv, to_texture_space, write_map, write_mesh
from bemap.parameterization import balanced_disk_map
from bemap.shapes import bumpy_cap


@pytest.fixture(scope="module")
def mapped():
    mesh = bumpy_cap(rings=6)
    return mesh, balanced_disk_map(mesh, beta=0.3).uv


def write_blender_obj(path: Path, mesh, uv, *, normals: bool = True, seed: int = 0) -> None:
    """The layout Blender's exporter uses: one ``vt`` per face corner, in an order of its own,
    more ``vt`` than ``v`` records, faces ``f v/vt/vn``."""
    st = to_texture_space(uv)
    corners = mesh.faces.ravel()
    order = np.random.default_rng(seed).permutation(corners.size)  # vt record j: corner order[j]
    slot = np.argsort(order)
    lines = [f"v {x:.17g} {y:.17g} {z:.17g}" for x, y, z in mesh.vertices]
    lines += [f"vt {u:.17g} {v:.17g}" for u, v in st[corners[order]]]
    lines += ["vn 0 0 1"] if normals else []
    tail = "/1" if normals else ""
    for f, face in enumerate(mesh.faces):
        lines.append("f " + " ".join(f"{face[c] + 1}/{slot[3 * f + c] + 1}{tail}"
                                     for c in range(3)))
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize("normals", [True, False])
def test_a_blender_layout_obj_map_reads_as_the_same_map(tmp_path, mapped, normals):
    mesh, uv = mapped
    write_blender_obj(tmp_path / "b.obj", mesh, uv, normals=normals)
    write_map(tmp_path / "m.npy", mesh, uv)
    a = read_uv(tmp_path / "b.obj", n_vertices=mesh.n_vertices)
    assert np.abs(a - read_uv(tmp_path / "m.npy")).max() < 1e-12


def test_metrics_of_a_blender_obj_map_equal_those_of_the_npy(tmp_path, mapped):
    """The defect: vt line k was paired with vertex k, and a fold-free map scored folds."""
    mesh, uv = mapped
    write_mesh(tmp_path / "mesh.ply", mesh, double=True)
    write_blender_obj(tmp_path / "b.obj", mesh, uv)
    write_map(tmp_path / "m.npy", mesh, uv)

    def metrics(map_path: Path) -> str:
        out = subprocess.run([sys.executable, "-m", "bemap", "metrics", str(tmp_path / "mesh.ply"),
                              "--uv", str(map_path)], capture_output=True, text=True, check=True)
        return out.stdout

    obj = metrics(tmp_path / "b.obj")
    assert "0 folds" in obj
    assert obj == metrics(tmp_path / "m.npy")


def test_bemaps_own_obj_still_reads(tmp_path, mapped):
    mesh, uv = mapped
    write_map(tmp_path / "m.obj", mesh, uv)
    assert np.abs(read_uv(tmp_path / "m.obj") - uv).max() < 1e-12


def test_a_uv_seam_is_refused(tmp_path, mapped):
    mesh, uv = mapped
    write_blender_obj(tmp_path / "b.obj", mesh, uv)
    text = (tmp_path / "b.obj").read_text().replace("\nvn", "\nvt 0.5 0.5\nvn", 1)
    lines = text.splitlines()
    first_f = next(i for i, line in enumerate(lines) if line.startswith("f "))
    n_vt = sum(line.startswith("vt ") for line in lines)
    corner = lines[first_f].split()[1].split("/")
    lines[first_f] = lines[first_f].replace("/".join(corner), f"{corner[0]}/{n_vt}/1", 1)
    (tmp_path / "b.obj").write_text("\n".join(lines) + "\n")
    with pytest.raises(MeshIOError, match="different UVs on different faces"):
        read_uv(tmp_path / "b.obj")


def test_corners_without_uvs_are_refused(tmp_path, mapped):
    mesh, uv = mapped
    write_blender_obj(tmp_path / "b.obj", mesh, uv)
    text = (tmp_path / "b.obj").read_text()
    lines = [line if not line.startswith("f ") else
             "f " + " ".join(c.split("/")[0] + "//1" for c in line.split()[1:])
             for line in text.splitlines()]
    (tmp_path / "b.obj").write_text("\n".join(lines) + "\n")
    with pytest.raises(MeshIOError, match="no vt index"):
        read_uv(tmp_path / "b.obj")


def test_unindexed_vt_records_must_match_the_vertices(tmp_path, mapped):
    mesh, uv = mapped
    lines = [f"v {x} {y} {z}" for x, y, z in mesh.vertices]
    lines += [f"vt {u} {v}" for u, v in to_texture_space(uv)[:-1]]
    lines += ["f " + " ".join(str(i + 1) for i in f) for f in mesh.faces]
    (tmp_path / "c.obj").write_text("\n".join(lines) + "\n")
    with pytest.raises(MeshIOError, match="name no vt indices"):
        read_uv(tmp_path / "c.obj")


@pytest.mark.parametrize("suffix", [".off", ".stl", ".OFF"])
def test_a_format_that_cannot_carry_the_map_is_refused(tmp_path, mapped, suffix):
    """The defect: write_map("m.off") and write_mesh("m.stl", uv=...) wrote no UVs, silently."""
    mesh, uv = mapped
    with pytest.raises(MeshIOError, match="would be lost"):
        write_map(tmp_path / f"m{suffix}", mesh, uv)
    with pytest.raises(MeshIOError, match="has no texture coordinates"):
        write_mesh(tmp_path / f"m{suffix}", mesh, uv=uv)
    assert list(tmp_path.iterdir()) == []  # nothing half-written


def test_a_flat_map_may_go_to_any_mesh_format(tmp_path, mapped):
    from bemap.io import read_mesh

    mesh, uv = mapped
    write_map(tmp_path / "flat.off", mesh, uv, flat=True)  # the geometry is the map
    back = read_mesh(tmp_path / "flat.off")
    assert np.abs(back.vertices[:, :2] - uv).max() < 1e-12


def test_param_to_an_off_file_exits_with_the_reason(tmp_path):
    from bemap.io import write_mesh as wm

    wm(tmp_path / "cap.ply", bumpy_cap(rings=4), double=True)
    out = subprocess.run([sys.executable, "-m", "bemap", "param", str(tmp_path / "cap.ply"), "-o",
                          str(tmp_path / "map.off")], capture_output=True, text=True)
    assert out.returncode != 0
    assert ".obj" in out.stderr and not (tmp_path / "map.off").exists()


def test_a_texture_header_over_disk_values_is_refused(tmp_path, mapped):
    """The defect: a CSV headed s,t whose values are disk coordinates was converted as if
    they were texture coordinates, without a word."""
    mesh, uv = mapped
    np.savetxt(tmp_path / "m.csv", uv, delimiter=",", header="s,t", comments="")
    with pytest.warns(UserWarning, match="s,t header .* but its values span"):
        read_uv(tmp_path / "m.csv")
    assert np.abs(read_uv(tmp_path / "m.csv", uv_space="disk") - uv).max() < 1e-12
    write_map(tmp_path / "ok.csv", mesh, uv, uv_space="texture")  # a true s,t file still reads
    assert np.abs(read_uv(tmp_path / "ok.csv") - uv).max() < 1e-12


def test_landmark_points_far_from_the_surface_are_refused():
    """The defect: points 1e6 away from a surface of diagonal ~2 were snapped silently."""
    from bemap.applications.landmarks import landmark_vertices
    from bemap.errors import LandmarkError

    mesh = bumpy_cap(rings=6)
    near = mesh.vertices[[3, 7]] + 1e-3
    assert landmark_vertices(near.tolist(), mesh.vertices, "points").tolist() == [3, 7]
    far = near.copy()
    far[1] += 1e6
    with pytest.raises(LandmarkError, match="1 of 2 points farther than 5%") as err:
        landmark_vertices(far.tolist(), mesh.vertices, "points")
    assert err.value.indices.tolist() == [1]


def test_register_refuses_landmarks_in_other_units(tmp_path, capsys):
    import json

    from bemap.cli import main

    a, b = bumpy_cap(8, rng=1), bumpy_cap(8, rng=2)
    write_mesh(tmp_path / "a.ply", a)
    write_mesh(tmp_path / "b.ply", b)
    interior = np.flatnonzero(~a.boundary_mask)[:6]
    pts = (b.vertices[interior] * 1000.0).tolist()  # millimetres against metres
    (tmp_path / "lm.json").write_text(json.dumps({"a": interior.tolist(), "b": pts}))
    code = main(["register", str(tmp_path / "a.ply"), str(tmp_path / "b.ply"), "--landmarks",
                 str(tmp_path / "lm.json"), "-o", str(tmp_path / "out.ply")])
    assert code == 1 and "units and frame" in capsys.readouterr().err
    assert not (tmp_path / "out.ply").exists()


@settings(max_examples=30, deadline=None)
@given(rows=st.integers(0, 70), seed=st.integers(0, 2**31 - 1))
def test_obj_rows_are_what_savetxt_writes_byte_for_byte(rows, seed):
    """The block formatter writes exactly np.savetxt's text, across block boundaries, for
    floats of every kind (signed zeros, subnormals, inf, nan, 17 digits) and indices of
    every length, 0 and negatives included."""
    import io

    from bemap.io import _obj

    rng = np.random.default_rng(seed)
    V = rng.normal(size=(rows, 3)) * 10.0 ** rng.integers(-310, 300, size=(rows, 3))
    specials = np.array([0.0, -0.0, np.inf, -np.inf, np.nan, 5e-324, 1.0 / 3.0])
    V.ravel()[rng.integers(0, V.size, size=min(V.size, 5))] = rng.choice(specials,
                                                                        min(V.size, 5))
    F = rng.integers(0, 2**40, size=(rows, 6)) // 10 ** rng.integers(0, 13, size=(rows, 6))
    G = F[:, :3] - rng.integers(0, 2, size=(rows, 3)) * 2**41   # negatives: formatted by Python
    for fmt, A in (("v %.17g %.17g %.17g", V), ("f %d/%d %d/%d %d/%d", F),
                   ("f %d %d %d", F[:, :3].astype(np.int32) // 512), ("f %d %d %d", G)):
        mine, theirs = io.StringIO(), io.StringIO()
        _obj.write_rows(mine, fmt, A, block=16)   # several blocks in a small test
        np.savetxt(theirs, A, fmt=fmt)
        assert mine.getvalue() == theirs.getvalue()
