"""Polygon faces (Blender's quads, n-gons) triangulated on reading, vertex order kept."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from bemap.errors import MeshIOError
from bemap.io import read_mesh, read_uv
from bemap.mesh import require_disk


def quad_grid(n: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """An n x n grid of quads on a bump: Blender's default export of a subdivided plane."""
    x, y = np.meshgrid(np.linspace(-1, 1, n + 1), np.linspace(-1, 1, n + 1))
    V = np.column_stack([x.ravel(), y.ravel(), 0.3 * np.exp(-(x ** 2 + y ** 2)).ravel()])
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    Q = np.column_stack([idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(),
                         idx[1:, :-1].ravel()])
    return V, Q


def write_obj(path, V, faces, *, vt: bool = False) -> None:
    lines = [f"v {a:.17g} {b:.17g} {c:.17g}" for a, b, c in V]
    if vt:
        lines += [f"vt {(a + 1) / 2:.17g} {(b + 1) / 2:.17g}" for a, b, _ in V]
    for f in faces:
        lines.append("f " + " ".join(f"{i + 1}/{i + 1}" if vt else str(i + 1) for i in f))
    path.write_text("\n".join(lines) + "\n")


def test_a_quad_obj_is_triangulated_in_order_without_ears(tmp_path):
    """Each quad becomes two triangles in its place, a fan from corner 0; the two corner
    quads whose lonely corner (in no other face) is 1 or 3 are fanned from corner 1, so that
    no triangle is an ear (the grid's four corners each lie in two triangles). Splitting a
    clean quad file is routine: no warning."""
    import warnings

    from bemap.mesh.checks import well_conditioning

    V, Q = quad_grid(6)
    write_obj(tmp_path / "q.obj", V, Q)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = read_mesh(tmp_path / "q.obj")
    assert np.array_equal(m.vertices, V)                       # vertices and order kept
    assert m.n_faces == 72
    uses = np.bincount(Q.ravel())
    lonely13 = (uses[Q[:, 1]] == 1) | (uses[Q[:, 3]] == 1)
    assert lonely13.sum() == 2
    fan0 = np.flatnonzero(~lonely13)
    assert np.array_equal(m.faces[2 * fan0], Q[fan0][:, [0, 1, 2]])   # quad j -> 2j, 2j+1
    assert np.array_equal(m.faces[2 * fan0 + 1], Q[fan0][:, [0, 2, 3]])
    fan1 = np.flatnonzero(lonely13)
    assert np.array_equal(m.faces[2 * fan1], Q[fan1][:, [1, 2, 3]])
    assert np.array_equal(m.faces[2 * fan1 + 1], Q[fan1][:, [1, 3, 0]])
    boundary = require_disk(m)
    assert boundary.size == 24
    assert well_conditioning(m, boundary).ears.size == 0


def test_mixed_triangles_and_an_ngon(tmp_path):
    V = np.array([[np.cos(t), np.sin(t), 0.0] for t in np.linspace(0, 2 * np.pi, 7)[:-1]]
                 + [[0.0, 0.0, 0.2]])
    write_obj(tmp_path / "n.obj", V, [[6, 0, 1], [6, 1, 2], [6, 2, 3, 4, 5, 0]])
    m = read_mesh(tmp_path / "n.obj")
    assert m.n_faces == 2 + 4
    assert m.faces[2:].tolist() == [[6, 2, 3], [6, 3, 4], [6, 4, 5], [6, 5, 0]]


def test_polygons_refuse_keeps_the_strict_behaviour(tmp_path):
    V, Q = quad_grid(3)
    write_obj(tmp_path / "q.obj", V, Q)
    with pytest.raises(MeshIOError, match="triangles only"):
        read_mesh(tmp_path / "q.obj", polygons="refuse")
    with pytest.raises(ValueError, match="polygons must be"):
        read_mesh(tmp_path / "q.obj", polygons="fan")


def test_faces_of_two_corners_are_refused(tmp_path):
    (tmp_path / "e.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2\n")
    with pytest.raises(MeshIOError, match="fewer than three corners"):
        read_mesh(tmp_path / "e.obj")


def test_a_quad_ply_is_triangulated(tmp_path):
    import meshio

    V, Q = quad_grid(4)
    meshio.write(str(tmp_path / "q.ply"), meshio.Mesh(V, [("quad", Q)]), binary=True)
    m = read_mesh(tmp_path / "q.ply")
    assert m.n_faces == 32 and require_disk(m).size == 16


def test_a_folding_fan_starts_from_the_next_corner(tmp_path):
    """An arrow-shaped (non-convex) quad fanned from its first corner would fold (its two
    triangles overlap, as in two of Blender's Suzanne quads): fanned from the next corner,
    the reflex one, it does not. A polygon every fan of which folds is refused."""
    V = np.array([[0, 0, 0], [2, 1, 0], [0, 2, 0], [1, 1, 0]], float)   # vertex 3 is reflex
    write_obj(tmp_path / "a.obj", V, [[2, 3, 0, 1]])      # the fan from 2 folds over
    m = read_mesh(tmp_path / "a.obj")
    assert m.faces.tolist() == [[3, 0, 1], [3, 1, 2]]
    d = np.cross(m.vertices[m.faces[:, 1]] - m.vertices[m.faces[:, 0]],
                 m.vertices[m.faces[:, 2]] - m.vertices[m.faces[:, 0]])[:, 2]
    assert (d > 0).all()
    # a bow tie (self-intersecting) quad: every fan folds
    write_obj(tmp_path / "b.obj", [[0, 0, 0], [2, 2, 0], [2, 0, 0], [0, 1, 0]], [[0, 1, 2, 3]])
    with pytest.raises(MeshIOError, match=r"not convex.*Triangulate Faces"):
        read_mesh(tmp_path / "b.obj")


def test_a_blender_quad_obj_maps_with_one_command(tmp_path):
    V, Q = quad_grid(8)
    write_obj(tmp_path / "q.obj", V, Q, vt=True)
    out = subprocess.run([sys.executable, "-m", "bemap", "param", str(tmp_path / "q.obj"),
                          "-o", str(tmp_path / "m.obj")], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "warning" not in out.stderr
    uv = read_uv(tmp_path / "m.obj")
    assert uv.shape == (len(V), 2) and np.allclose(np.abs(uv[[0, 8, 80]]).max(), 1.0, atol=0.3)


def test_a_ply_header_longer_than_64_kib_reads(tmp_path):
    """The defect: a valid PLY whose comments made its header longer than 64 KiB was refused
    as malformed (an undocumented limit); the limit is now 16 MiB, named in the message."""
    from bemap.io import write_mesh
    from bemap.shapes import bumpy_cap

    write_mesh(tmp_path / "a.ply", bumpy_cap(4))
    head, rest = (tmp_path / "a.ply").read_bytes().split(b"end_header\n", 1)
    lines = head.split(b"\n")
    long = b"\n".join([*lines[:2], *[b"comment " + b"x" * 100] * 2000, *lines[2:]])
    (tmp_path / "b.ply").write_bytes(long + b"end_header\n" + rest)
    assert len(long) > 65536
    assert read_mesh(tmp_path / "b.ply").n_faces == read_mesh(tmp_path / "a.ply").n_faces
    (tmp_path / "c.ply").write_bytes(b"ply\nformat ascii 1.0\n" + b"comment x\n" * 100)
    with pytest.raises(MeshIOError, match="first 16 MiB"):
        read_mesh(tmp_path / "c.ply")
