"""Files as other tools write them: indented and interleaved OBJ, float PLY indices, glTF from
trimesh and by hand (strides, sparse accessors, node transforms, strips)."""

from __future__ import annotations

import base64
import json

import numpy as np
import pytest

from bemap.errors import MeshIOError
from bemap.io import FORMATS, read_corner_uv, read_mesh, read_uv
from bemap.mesh import require_disk, weld
from bemap.shapes import bumpy_cap


def test_indented_obj_records_are_read(tmp_path):
    """The defect: an indented f line was dropped and an indented v line shifted every later
    index. Records may be indented, lines may end in CR LF."""
    text = "v 0 0 0\n  v 1 0 0\n\tv 0 1 0\nv 1 1 0\r\nf 1 2 3\r\n   f 2 4 3\n"
    (tmp_path / "i.obj").write_text(text)
    m = read_mesh(tmp_path / "i.obj")
    assert m.n_vertices == 4 and m.faces.tolist() == [[0, 1, 2], [1, 3, 2]]


def test_negative_obj_indices_count_back_from_the_records_read_so_far(tmp_path):
    """The defect: -1 meant the file's last vertex, so a valid interleaved file (each face
    right after its own three vertices, as some exporters write) was read as duplicates."""
    cap = bumpy_cap(3)
    lines = []
    for f in cap.faces:
        lines += [f"v {x:.17g} {y:.17g} {z:.17g}" for x, y, z in cap.vertices[f]]
        lines += [f"vt {x:.17g} {y:.17g}" for x, y, _ in cap.vertices[f]]
        lines.append("f -3/-3 -2/-2 -1/-1")
    (tmp_path / "n.obj").write_text("\n".join(lines) + "\n")
    soup = read_mesh(tmp_path / "n.obj")
    assert soup.n_vertices == 3 * cap.n_faces
    assert np.array_equal(soup.faces, np.arange(3 * cap.n_faces).reshape(-1, 3))
    assert np.array_equal(soup.vertices[soup.faces], cap.vertices[cap.faces])
    C = read_corner_uv(tmp_path / "n.obj")
    assert np.allclose(C, cap.vertices[cap.faces][..., :2])
    w = weld(soup)                                     # the soup stitched back: the cap
    assert w.mesh.n_vertices == cap.n_vertices
    require_disk(w.mesh)
    (tmp_path / "bad.obj").write_text("v 0 0 0\nf -1 -2 -3\nv 1 0 0\nv 0 1 0\n")
    with pytest.raises(MeshIOError, match="counting back from the last vertex record"):
        read_mesh(tmp_path / "bad.obj")


def test_a_fractional_ply_index_is_refused(tmp_path):
    header = ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
              "property float z\nelement face 1\nproperty list uchar float vertex_indices\n"
              "end_header\n")
    (tmp_path / "f.ply").write_text(header + "0 0 0\n1 0 0\n0 1 0\n3 0 1.5 2\n")
    with pytest.raises(MeshIOError, match=r"whole numbers.*first face 0"):
        read_mesh(tmp_path / "f.ply")
    (tmp_path / "g.ply").write_text(header + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
    assert read_mesh(tmp_path / "g.ply").faces.tolist() == [[0, 1, 2]]


def test_the_format_table_names_every_suffix():
    assert set(FORMATS) == {".obj", ".ply", ".off", ".stl", ".glb", ".gltf"}
    assert all(f.read is not None for f in FORMATS.values())
    assert {s for s, f in FORMATS.items() if f.uv and f.write} == {".obj", ".ply", ".glb"}


def test_a_trimesh_glb_reads_with_its_uvs(tmp_path):
    trimesh = pytest.importorskip("trimesh")
    cap = bumpy_cap(4)
    uv = (cap.vertices[:, :2] + 1) / 2
    tm = trimesh.Trimesh(cap.vertices, cap.faces, process=False,
                         visual=trimesh.visual.TextureVisuals(
                             uv=uv, material=trimesh.visual.material.SimpleMaterial()))
    tm.export(tmp_path / "t.glb")
    m = read_mesh(tmp_path / "t.glb")
    assert np.allclose(m.vertices, cap.vertices, atol=1e-6)          # float32 in the file
    assert np.array_equal(m.faces, cap.faces)
    assert np.allclose(read_corner_uv(tmp_path / "t.glb"), uv[cap.faces], atol=1e-6)
    assert np.allclose(read_uv(tmp_path / "t.glb", uv_space="texture"),
                       2 * uv - 1, atol=1e-6)


def _gltf(tmp_path, *, nodes, meshes, accessors, views, blob, name="h.gltf"):
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
           "nodes": nodes, "meshes": meshes, "accessors": accessors, "bufferViews": views,
           "buffers": [{"byteLength": len(blob), "uri": "data:application/octet-stream;base64,"
                        + base64.b64encode(blob).decode()}]}
    (tmp_path / name).write_text(json.dumps(doc))
    return tmp_path / name


def test_a_hand_made_gltf_with_stride_sparse_transform_and_strip(tmp_path):
    """Interleaved positions and UVs (byteStride 20), a sparse accessor moving one vertex,
    a parent node's translation and a child's scale, a triangle strip, uint8 indices."""
    P = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], np.float32)
    T = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], np.float32)
    inter = np.hstack([P, T]).astype(np.float32).tobytes()          # 20 bytes per vertex
    strip = np.array([0, 1, 2, 3], np.uint8).tobytes()
    sparse_idx = np.array([3], np.uint16).tobytes()
    sparse_val = np.array([[2, 2, 0]], np.float32).tobytes()
    blob = inter + strip + sparse_idx + b"\0\0" + sparse_val
    views = [{"buffer": 0, "byteOffset": 0, "byteLength": 80, "byteStride": 20},
             {"buffer": 0, "byteOffset": 80, "byteLength": 4},
             {"buffer": 0, "byteOffset": 84, "byteLength": 2},
             {"buffer": 0, "byteOffset": 88, "byteLength": 12}]
    accessors = [
        {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
         "sparse": {"count": 1, "indices": {"bufferView": 2, "componentType": 5123},
                    "values": {"bufferView": 3}}},
        {"bufferView": 0, "byteOffset": 12, "componentType": 5126, "count": 4, "type": "VEC2"},
        {"bufferView": 1, "componentType": 5121, "count": 4, "type": "SCALAR"}]
    nodes = [{"translation": [10, 0, 0], "children": [1]}, {"scale": [2, 2, 2], "mesh": 0}]
    meshes = [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "indices": 2,
                               "mode": 5}]}]
    path = _gltf(tmp_path, nodes=nodes, meshes=meshes, accessors=accessors, views=views,
                 blob=blob)
    m = read_mesh(path)
    expect = 2 * np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 2, 0]]) + [10, 0, 0]
    assert np.allclose(m.vertices, expect)
    assert m.faces.tolist() == [[0, 1, 2], [1, 3, 2]]                # both counter-clockwise
    C = read_corner_uv(path)
    assert np.allclose(C[1], [[1, 1], [1, 0], [0, 0]])               # t = 1 - v
    (tmp_path / "x.gltf").write_text(json.dumps({
        "asset": {"version": "2.0"}, "extensionsRequired": ["KHR_draco_mesh_compression"]}))
    with pytest.raises(MeshIOError, match="KHR_draco_mesh_compression"):
        read_mesh(tmp_path / "x.gltf")


@pytest.mark.parametrize("damage", ["truncated", "garbage", "empty"])
def test_broken_glb_files_are_one_line_errors(tmp_path, damage):
    trimesh = pytest.importorskip("trimesh")
    cap = bumpy_cap(3)
    data = trimesh.Trimesh(cap.vertices, cap.faces, process=False).export(file_type="glb")
    bad = {"truncated": data[: len(data) // 2], "garbage": b"glTF" + b"\x07" * 40,
           "empty": b""}[damage]
    (tmp_path / "b.glb").write_bytes(bad)
    with pytest.raises(MeshIOError, match=r"cannot read b\.glb"):
        read_mesh(tmp_path / "b.glb")


def test_an_stl_is_stitched_along_its_edges_not_at_points(tmp_path):
    """An STL is a triangle soup. Merging identical corner points (meshio's way) also
    joins parts that touch at one point, as Suzanne's eyes touch her head, into a pinched
    vertex; bemap stitches the soup along its coincident edges instead."""
    import meshio

    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0], [1, 1, 0.0]])
    F = np.array([[0, 1, 2], [0, 3, 4], [1, 5, 2]])     # two parts meeting at vertex 0
    meshio.write(str(tmp_path / "t.stl"), meshio.Mesh(V, [("triangle", F)]), binary=True)
    m = read_mesh(tmp_path / "t.stl")
    assert m.n_faces == 3 and m.n_vertices == 7                  # vertex 0 twice: two parts
    from bemap.mesh import connected_components

    assert connected_components(m)[0] == 2
