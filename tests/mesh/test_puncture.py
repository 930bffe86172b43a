"""Opening a closed genus-0 surface into a disk: bemap.puncture and --puncture."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bemap import puncture
from bemap.cli import main
from bemap.errors import NotADiskError
from bemap.io import read_uv, write_mesh
from bemap.mesh import TriMesh, require_disk
from bemap.mesh.repair import default_puncture_vertex
from bemap.shapes import bumpy_cap
from tests.conftest import shared_mesh


def icosphere(subdivisions: int = 2) -> TriMesh:
    """A closed genus-0 surface: the icosahedron subdivided, on the unit sphere."""
    t = (1 + 5 ** 0.5) / 2
    V = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
                  [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]],
                 dtype=float)
    F = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9],
                  [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2],
                  [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10],
                  [8, 6, 7], [9, 8, 1]])
    for _ in range(subdivisions):
        e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
        uniq, inv = np.unique(e, axis=0, return_inverse=True)
        mid = len(V) + inv.reshape(3, -1).T
        V = np.vstack([V, 0.5 * (V[uniq[:, 0]] + V[uniq[:, 1]])])
        a, b, c = F.T
        ab, bc, ca = mid.T
        F = np.vstack([np.column_stack(x) for x in ((a, ab, ca), (ab, b, bc), (ca, bc, c),
                                                    (ab, bc, ca))])
    return TriMesh(V / np.linalg.norm(V, axis=1, keepdims=True), F)


def test_a_puncture_leaves_a_disk_with_the_other_vertices_in_order():
    sphere = icosphere(2)
    r = puncture(sphere, vertex=7)
    assert r.mesh.n_vertices == sphere.n_vertices - 1
    assert r.kept_vertices.tolist() == [i for i in range(sphere.n_vertices) if i != 7]
    assert np.array_equal(r.mesh.vertices, np.delete(sphere.vertices, 7, axis=0))
    assert require_disk(r.mesh).size == 5  # an icosahedron vertex: valence 5
    wider = puncture(sphere, vertex=7, rings=3)
    assert wider.mesh.n_faces < r.mesh.n_faces and require_disk(wider.mesh).size > 5


def test_the_default_puncture_is_the_lowest_vertex_along_y():
    sphere = icosphere(1)
    v = default_puncture_vertex(sphere)
    assert sphere.vertices[v, 1] == sphere.vertices[:, 1].min()
    assert v not in puncture(sphere).kept_vertices


def test_what_a_puncture_refuses():
    with pytest.raises(NotADiskError, match="boundary already"):
        puncture(bumpy_cap(rings=4))
    two = icosphere(0)
    both = TriMesh(np.vstack([two.vertices, two.vertices + 5]),
                   np.vstack([two.faces, two.faces + two.n_vertices]))
    with pytest.raises(NotADiskError, match="2 component"):
        puncture(both)
    with pytest.raises(ValueError, match="vertex must be"):
        puncture(icosphere(0), vertex=99)
    with pytest.raises(ValueError, match="rings must be"):
        puncture(icosphere(0), rings=0)


def test_a_closed_mesh_maps_from_the_cli_with_one_command(tmp_path, capsys):
    write_mesh(tmp_path / "sphere.ply", icosphere(3), double=True)
    code = main(["param", str(tmp_path / "sphere.ply"), "-o", str(tmp_path / "m.obj"),
                 "--puncture", "--puncture-rings", "3", "--json"])
    report = json.loads(capsys.readouterr().out)
    assert code == 0 and report["folds"] == 0
    assert report["punctured"]["removed_vertices"] > 1
    uv = read_uv(tmp_path / "m.obj")
    assert np.allclose(np.linalg.norm(uv, axis=1).max(), 1.0)


def test_without_puncture_the_closed_mesh_error_names_the_tool(tmp_path, capsys):
    write_mesh(tmp_path / "sphere.ply", icosphere(1))
    assert main(["param", str(tmp_path / "sphere.ply"), "-o", str(tmp_path / "m.obj")]) == 1
    assert "--puncture" in capsys.readouterr().err
    assert main(["param", str(tmp_path / "sphere.ply"), "-o", str(tmp_path / "m.obj"),
                 "--puncture-rings", "2"]) == 2


@pytest.mark.slow
def test_the_shared_closed_heads_open_into_fold_free_disk_maps():
    from bemap import balanced_disk_map, distortion_summary, read_mesh

    for name in ("david_head", "bimba_50k"):
        mesh = read_mesh(shared_mesh(f"closed/{name}.ply"))
        opened = puncture(mesh, rings=4).mesh
        s = distortion_summary(opened, balanced_disk_map(opened).uv)
        assert s["folds"] == 0, name


# ---- a cut along a seam ----------------------------------------------------------------------

def _geodesic_path(mesh: TriMesh, a: int, b: int) -> np.ndarray:
    """The shortest edge path from a to b (Dijkstra on edge lengths)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    E = mesh.edges
    w = np.linalg.norm(mesh.vertices[E[:, 0]] - mesh.vertices[E[:, 1]], axis=1)
    G = coo_matrix((w, (E[:, 0], E[:, 1])), shape=(mesh.n_vertices,) * 2).tocsr()
    _, pred = dijkstra(G, directed=False, indices=a, return_predecessors=True)
    path = [b]
    while path[-1] != a:
        path.append(int(pred[path[-1]]))
    return np.array(path[::-1])


def _check_cut(mesh: TriMesh, seam: np.ndarray):
    from bemap import cut_seam

    r = cut_seam(mesh, seam)
    k = len(seam)
    n = mesh.n_vertices
    assert r.mesh.n_vertices == n + k - 2 and r.mesh.n_faces == mesh.n_faces
    assert r.kept_vertices.tolist() == [*range(n), *seam[1:-1].tolist()]
    assert np.array_equal(r.mesh.vertices, mesh.vertices[r.kept_vertices])
    assert np.array_equal(r.kept_vertices[r.mesh.faces], mesh.faces)   # the same faces
    B = require_disk(r.mesh)
    assert len(B) == 2 * (k - 1)
    assert sorted(set(r.kept_vertices[B].tolist())) == sorted(seam.tolist())
    right = r.mesh.faces >= n               # the copies sit on one side of the path only
    faces_right = np.flatnonzero(right.any(axis=1))
    left_of = {(int(seam[i]), int(seam[i + 1])) for i in range(k - 1)}
    H = mesh.faces[faces_right]
    directed = {(int(x), int(y)) for f in H for x, y in zip(f, np.roll(f, -1), strict=True)}
    assert not directed & left_of             # no face right of the path runs along it forward
    return r


@pytest.mark.parametrize(("a", "b"), [(0, 3), (5, 40), (7, 100)])
def test_a_seam_cut_opens_a_sphere_into_a_disk_keeping_every_face(a, b):
    sphere = icosphere(2)
    _check_cut(sphere, _geodesic_path(sphere, a, b))


def test_a_seam_cut_sphere_maps_fold_free_with_its_boundary_on_the_seam():
    from bemap import balanced_disk_map, distortion_summary

    sphere = icosphere(3)
    seam = _geodesic_path(sphere, 0, 3)       # pole to pole, about half the sphere
    r = _check_cut(sphere, seam)
    uv = balanced_disk_map(r.mesh).uv
    assert distortion_summary(r.mesh, uv)["folds"] == 0
    B = require_disk(r.mesh)
    assert np.allclose(np.linalg.norm(uv[B], axis=1), 1.0)
    # a seam vertex's two copies land on two different points of the circle
    inner = seam[1:-1]
    copies = sphere.n_vertices + np.arange(inner.size)
    assert np.linalg.norm(uv[inner] - uv[copies], axis=1).min() > 1e-3


def test_what_a_seam_cut_refuses():
    from bemap import cut_seam

    sphere = icosphere(1)
    path = _geodesic_path(sphere, 0, 3)
    with pytest.raises(ValueError, match="at least 3"):
        cut_seam(sphere, path[:2])
    with pytest.raises(ValueError, match="share no edge"):
        cut_seam(sphere, np.array([path[0], path[2], path[1]]) if len(path) > 2 else path)
    with pytest.raises(ValueError, match="once"):
        cut_seam(sphere, np.r_[path, path[0]])
    with pytest.raises(ValueError, match=r"in \[0, "):
        cut_seam(sphere, np.r_[path, 10_000])
    with pytest.raises(NotADiskError, match="boundary already"):
        cut_seam(bumpy_cap(rings=4), [0, 1, 2])


def test_a_closed_mesh_maps_along_a_seam_from_the_cli(tmp_path, capsys):
    sphere = icosphere(3)
    seam = _geodesic_path(sphere, 0, 3)
    write_mesh(tmp_path / "sphere.ply", sphere, double=True)
    (tmp_path / "seam.txt").write_text("\n".join(map(str, seam)) + "\n")
    (tmp_path / "seam.json").write_text(json.dumps(seam.tolist()))
    for name in ("seam.txt", "seam.json"):
        out = tmp_path / f"{name}.obj"
        assert main(["param", str(tmp_path / "sphere.ply"), "-o", str(out), "--seam",
                     str(tmp_path / name), "--json"]) == 0
        report = json.loads(capsys.readouterr().out)
        assert report["folds"] == 0 and report["seam"]["vertices"] == len(seam)
        assert report["n_vertices"] == sphere.n_vertices + len(seam) - 2
        assert len(read_uv(out)) == report["n_vertices"]
    (tmp_path / "bad.txt").write_text(f"{seam[0]} {seam[2]}\n{seam[1]}")
    assert main(["param", str(tmp_path / "sphere.ply"), "-o", str(tmp_path / "x.obj"),
                 "--seam", str(tmp_path / "bad.txt")]) == 2
    assert "share no edge" in capsys.readouterr().err
    assert main(["param", str(tmp_path / "sphere.ply"), "-o", str(tmp_path / "x.obj"),
                 "--seam", str(tmp_path / "seam.txt"), "--puncture"]) == 2
    assert "give one" in capsys.readouterr().err
    assert not (tmp_path / "x.obj").exists()


def test_a_path_split_inside_a_disk_is_a_slit_with_a_second_boundary_loop():
    """split_along_path inside a disk: the inner vertices doubled, the copies on the path's
    right only, every face kept, and the slit a second boundary loop through the path."""
    from scipy.sparse.csgraph import shortest_path

    from bemap.mesh import boundary_loops
    from bemap.mesh.repair import split_along_path
    from bemap.shapes import planar_disk

    disk = planar_disk(rings=8)
    inner = np.flatnonzero(np.linalg.norm(disk.vertices[:, :2], axis=1) < 0.6)
    a, b = inner[np.argmin(disk.vertices[inner, 0])], inner[np.argmax(disk.vertices[inner, 0])]
    _, pred = shortest_path(_graph(disk), indices=int(a), return_predecessors=True)
    path = [int(b)]
    while path[-1] != a:
        path.append(int(pred[path[-1]]))
    path = np.array(path[::-1])
    r = split_along_path(disk, path)
    n, k = disk.n_vertices, len(path)
    assert r.mesh.n_vertices == n + k - 2 and r.mesh.n_faces == disk.n_faces
    assert np.array_equal(r.kept_vertices[r.mesh.faces], disk.faces)
    loops = boundary_loops(r.mesh)
    assert len(loops) == 2
    slit = min(loops, key=len)
    assert len(slit) == 2 * (k - 1)
    assert sorted(set(r.kept_vertices[slit].tolist())) == sorted(path.tolist())
    # the copies' faces lie on one side: below the path (it runs towards +x, faces are
    # counter-clockwise seen from +z)
    C = disk.vertices[disk.faces[(r.mesh.faces >= n).any(axis=1)]].mean(axis=1)
    ys = np.interp(C[:, 0], disk.vertices[path, 0], disk.vertices[path, 1])
    assert (C[:, 1] < ys + 1e-9).mean() > 0.9
    with pytest.raises(ValueError, match="only the ends of a path"):
        split_along_path(disk, _through_boundary(disk))


def _graph(mesh):
    from scipy.sparse import coo_matrix

    E = mesh.edges
    w = np.linalg.norm(mesh.vertices[E[:, 0]] - mesh.vertices[E[:, 1]], axis=1)
    return coo_matrix((np.r_[w, w], (np.r_[E[:, 0], E[:, 1]], np.r_[E[:, 1], E[:, 0]])),
                      shape=(mesh.n_vertices,) * 2).tocsr()


def _through_boundary(mesh):
    """Three vertices joined by edges whose middle one is on the boundary."""
    from bemap.mesh import boundary_loops

    loop = boundary_loops(mesh)[0]
    return [int(loop[0]), int(loop[1]), int(loop[2])]
