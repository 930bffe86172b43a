"""The whole-array binary PLY reader (`bemap.io._ply.read_binary_triangles`) against meshio:
the same points, faces and UVs on every layout it takes, and meshio's reading of every
layout it declines (other elements, face properties, polygons)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bemap import read_mesh
from bemap.errors import MeshIOError
from bemap.io import _mesh
from bemap.io._ply import read_binary_triangles
from bemap.shapes import bumpy_cap

plyfile = pytest.importorskip("plyfile")

def _write(path, V, F, *, order, extra, count, index, face_prop, polygon):
    fields = [("x", "f4"), ("y", "f4"), ("z", "f4"), *extra]
    vert = np.empty(len(V), dtype=[(n, order + t) for n, t in fields])
    for k, n in enumerate("xyz"):
        vert[n] = V[:, k]
    for n, t in extra:
        vert[n] = (np.arange(len(V)) % 100) / (7.0 if t[0] == "f" else 1.0)
    rows = [list(f) for f in F]
    if polygon:
        rows[0] = rows[0] + [rows[1][2]]
    fdtype = [("vertex_indices", "O")] + ([("flag", order + "i4")] if face_prop else [])
    face = np.empty(len(F), dtype=fdtype)
    face["vertex_indices"] = [np.array(r, dtype=order + index) for r in rows]
    if face_prop:
        face["flag"] = 1
    el_f = plyfile.PlyElement.describe(face, "face", len_types={"vertex_indices": count},
                                       val_types={"vertex_indices": index})
    plyfile.PlyData([plyfile.PlyElement.describe(vert, "vertex"), el_f], text=False,
                    byte_order=order).write(str(path))


@settings(max_examples=30, deadline=None)
@given(order=st.sampled_from(["<", ">"]),
       extra=st.lists(st.sampled_from([("s", "f4"), ("t", "f4"), ("nx", "f8"), ("red", "u1"),
                                       ("quality", "i2"), ("u", "f8"), ("v", "f8")]),
                      unique_by=lambda p: p[0], max_size=5),
       count=st.sampled_from(["u1", "i4", "u2"]), index=st.sampled_from(["i4", "u4"]),
       face_prop=st.booleans(), polygon=st.booleans(), seed=st.integers(0, 1000))
def test_whole_array_reading_is_meshios(tmp_path_factory, order, extra, count, index,
                                        face_prop, polygon, seed):
    """The fast reader takes exactly the files of one triangle list and scalar vertices
    (plyfile writes them here), reads the written arrays and UVs, and agrees with meshio
    wherever meshio reads the file at all."""
    mesh = bumpy_cap(4, rng=seed)
    V, F = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    path = tmp_path_factory.mktemp("ply") / "m.ply"
    _write(path, V, F, order=order, extra=extra, count=count, index=index,
           face_prop=face_prop, polygon=polygon)
    taken = read_binary_triangles(path) is not None
    assert taken == (not face_prop and not polygon)
    original = _mesh.read_binary_triangles
    try:
        _mesh.read_binary_triangles = lambda p: None
        slow = _mesh._read_meshio_file(path, "triangulate")
    except MeshIOError:
        slow = None   # meshio 5.3 reads no short vertex property, no ushort list count
    finally:
        _mesh.read_binary_triangles = original
    if not taken:
        return
    fast = _mesh._read_meshio_file(path, "triangulate")
    np.testing.assert_array_equal(fast[0], V.astype(np.float32).astype(np.float64))
    np.testing.assert_array_equal(fast[1], F)
    names = {n for n, _ in extra}
    uv = next((pair for pair in (("s", "t"), ("u", "v")) if set(pair) <= names), None)
    assert (fast[2] is None) == (uv is None)
    if uv is not None:
        written = np.column_stack([(np.arange(len(V)) % 100) / 7.0] * 2)
        kind = dict(extra)[uv[0]]
        expect = written.astype(np.float32) if kind == "f4" else written
        np.testing.assert_array_equal(fast[2], expect[F])
    if slow is not None:
        for a, b in zip(fast, slow, strict=True):
            np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("tool", ["trimesh", "pyvista"])
def test_files_of_other_tools_take_the_fast_reader(tmp_path, tool):
    """trimesh's and pyvista's (VTK's) binary PLYs, normals included, are read whole, to
    the mesh they were given."""
    mod = pytest.importorskip(tool)
    mesh = bumpy_cap(6, rng=3)
    p = tmp_path / f"{tool}.ply"
    if tool == "trimesh":
        tm = mod.Trimesh(mesh.vertices, mesh.faces, process=False)
        p.write_bytes(tm.export(file_type="ply", encoding="binary"))
    else:
        cells = np.column_stack([np.full(mesh.n_faces, 3), mesh.faces]).ravel()
        pd = mod.PolyData(np.asarray(mesh.vertices), cells)
        pd.point_data["Normals"] = np.tile([0.0, 0.0, 1.0], (mesh.n_vertices, 1))
        pd.save(str(p), binary=True)
    assert read_binary_triangles(p) is not None
    back = read_mesh(p)
    np.testing.assert_array_equal(back.faces, mesh.faces)
    np.testing.assert_allclose(back.vertices, mesh.vertices, rtol=1e-6, atol=1e-6)


def test_a_bad_index_in_a_fast_file_is_named(tmp_path):
    from bemap.mesh import TriMesh

    p = tmp_path / "bad.ply"
    from bemap import write_mesh
    write_mesh(p, TriMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]]))
    data = bytearray(p.read_bytes())
    data[-4:] = (7).to_bytes(4, "little")   # the last index of the last face
    p.write_bytes(bytes(data))
    assert read_binary_triangles(p) is not None
    with pytest.raises(MeshIOError, match="face indices must name one of its 3 vertices"):
        read_mesh(p)
