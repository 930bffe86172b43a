"""Welding a surface cut along coincident edges, and keeping one loose part."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bemap.errors import NonManifoldError, NotADiskError
from bemap.jobs.repairs import Repairs, repair_mesh
from bemap.mesh import TriMesh, keep_component, keep_largest, require_disk, weld
from bemap.mesh.weld import weld_candidates
from bemap.shapes import bumpy_cap, hemisphere
from tests.mesh.test_puncture import icosphere


def split_by_groups(mesh: TriMesh, groups: np.ndarray) -> TriMesh:
    """The mesh as an exporter writes it: one vertex per (vertex, face group) pair, the
    copies in order of first use (what Blender's PLY and glTF exports do at UV seams)."""
    corner_v = mesh.faces.ravel()
    corner_g = np.repeat(groups, 3)
    key = corner_v * (groups.max() + 1) + corner_g
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    V = mesh.vertices[corner_v[first[order]]]
    return TriMesh(V, rank[inverse].reshape(-1, 3))


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), n_groups=st.integers(1, 12))
def test_weld_undoes_any_split_into_face_groups(seed, n_groups):
    mesh = bumpy_cap(5)
    groups = np.random.default_rng(seed).integers(0, n_groups, mesh.n_faces)
    cut = split_by_groups(mesh, groups)
    w = weld(cut)
    assert w.mesh.n_vertices == mesh.n_vertices
    assert w.merged == cut.n_vertices - mesh.n_vertices
    # the same surface: every welded face has the original face's corner positions
    assert np.array_equal(w.mesh.vertices[w.mesh.faces], mesh.vertices[mesh.faces])
    assert np.array_equal(w.mesh.vertices[w.vertex_map], cut.vertices)
    assert np.array_equal(w.kept_vertices, np.sort(w.kept_vertices))   # order kept
    require_disk(w.mesh)


def test_a_split_surface_is_refused_with_the_weld_hint():
    mesh = hemisphere(5)
    groups = (mesh.vertices[mesh.faces].mean(axis=1)[:, 0] > 0).astype(int)
    cut = split_by_groups(mesh, groups)
    assert weld_candidates(cut) > 0 and weld_candidates(mesh) == 0
    with pytest.raises(NotADiskError, match=r"--weld"):
        require_disk(cut)


def test_parts_touching_at_a_point_stay_apart():
    """Suzanne's eyes touch her head at one vertex each: not a seam, so not welded."""
    V = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 0], [-1, 0, 0], [0, -1, 0]]
    w = weld(TriMesh(V, [[0, 1, 2], [3, 4, 5]]))
    assert w.merged == 0 and w.point_contacts == 2
    assert w.mesh.n_vertices == 6


def test_the_tolerance_is_a_distance():
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 0, 1e-4], [1, 1, 1e-4], [0, 1, 0]])
    F = [[0, 1, 2], [3, 4, 5]]
    assert weld(TriMesh(V, F)).merged == 0                  # 1e-4 apart: two parts
    assert weld(TriMesh(V, F), tolerance=1e-3).merged == 2
    # a tolerance wider than a face: no edge has two distinct ends, so nothing is a seam
    assert weld(TriMesh(V, F), tolerance=2.0).merged == 0
    with pytest.raises(ValueError, match="finite distance"):
        weld(TriMesh(V, F), tolerance=float("nan"))


def test_keep_largest_and_component():
    a = bumpy_cap(3)
    b = bumpy_cap(4)
    both = TriMesh(np.vstack([a.vertices, b.vertices + 5]),
                   np.vstack([a.faces, b.faces + a.n_vertices]))
    with pytest.raises(NotADiskError, match=r"--keep-largest or --component K"):
        require_disk(both)
    big = keep_largest(both)
    assert big.mesh.n_faces == b.n_faces
    assert np.array_equal(big.kept_vertices, np.arange(a.n_vertices, both.n_vertices))
    assert keep_component(both, 0).mesh.n_faces == a.n_faces
    with pytest.raises(ValueError, match=r"component in 0..1"):
        keep_component(both, 2)


def test_pinched_seams_say_weld():
    """A grid cut into two halves that share the middle vertex only (not edge-adjacent
    groups): the split looks pinched; the error names --weld."""
    mesh = bumpy_cap(4)
    groups = (np.arange(mesh.n_faces) % 2)
    cut = split_by_groups(mesh, groups)
    with pytest.raises((NotADiskError, NonManifoldError), match="--weld"):
        require_disk(cut)


def test_repair_indices_name_the_input_vertices():
    """--remove-unreferenced renumbers the vertices; --puncture V still names input V."""
    sphere = icosphere(2)
    V = np.vstack([[[9.0, 9, 9]], sphere.vertices])          # an unreferenced vertex 0
    mesh = TriMesh(V, sphere.faces + 1)
    r = repair_mesh(mesh, Repairs(remove_unreferenced=True, puncture=7))
    assert r.report["punctured"]["vertex"] == 7
    assert 7 not in r.input_vertex.tolist()                    # input vertex 7 is cut out
    assert 6 in r.input_vertex.tolist() or r.report["punctured"]["removed_vertices"] > 1
    with pytest.raises(ValueError, match="vertex 0 of the input was removed"):
        repair_mesh(mesh, Repairs(remove_unreferenced=True, puncture=0))


def test_huge_puncture_rings_end_at_once():
    sphere = icosphere(1)
    with pytest.raises(NotADiskError, match="removes every face"):
        repair_mesh(sphere, Repairs(puncture=0, puncture_rings=10**9))


def test_fill_holes_all_then_puncture_keeps_the_input_faces(tmp_path, capsys):
    """A sphere with two holes (a head with its eye sockets): every hole closed, then
    opened at a vertex of the user's choosing; the output is the input's own faces less
    the puncture's fan, mapped fold-free."""
    from bemap.cli import main
    from bemap.io import read_mesh, read_uv, write_mesh
    from bemap.mesh.repair import keep_faces

    sphere = icosphere(3)
    top, side = int(np.argmax(sphere.vertices[:, 2])), int(np.argmax(sphere.vertices[:, 0]))
    holed = keep_faces(sphere, ~np.isin(sphere.faces, [top, side]).any(axis=1)).mesh
    write_mesh(tmp_path / "holed.ply", holed, double=True)
    low = int(np.argmin(holed.vertices[:, 1]))
    assert main(["param", str(tmp_path / "holed.ply"), "--fill-holes", "all", "--puncture",
                 str(low), "-m", "conformal", "-o", str(tmp_path / "m.obj"), "--json"]) == 0
    import json

    rep = json.loads(capsys.readouterr().out)
    ring = [int(np.isin(sphere.faces, [v]).any(axis=1).sum()) for v in (top, side)]
    assert sorted(rep["filled_all"]["loops"]) == sorted(ring)   # each hole's rim
    assert rep["folds"] == 0
    out = read_mesh(tmp_path / "m.obj")
    fan = np.isin(holed.faces, [low]).any(axis=1)
    assert out.n_faces == holed.n_faces - fan.sum()           # the patches are not written
    assert out.n_vertices == holed.n_vertices - 1
    assert read_uv(tmp_path / "m.obj").shape == (out.n_vertices, 2)
    for argv in (["--fill-holes", "all"], ["--fill-holes", "some"]):
        assert main(["param", str(tmp_path / "holed.ply"), *argv, "-o",
                     str(tmp_path / "x.obj")]) == 2
        assert "usage error" in capsys.readouterr().err


def test_split_nonmanifold_cuts_fins_and_point_contacts_into_sheets(fin, hourglass):
    from bemap.mesh import connected_components, require_manifold, split_nonmanifold

    for bad in (fin, hourglass):
        r = split_nonmanifold(bad)
        require_manifold(r.mesh)                       # every sheet is manifold
        assert np.array_equal(r.mesh.vertices, bad.vertices[r.kept_vertices])
        assert np.array_equal(r.kept_vertices, np.sort(r.kept_vertices))  # input order
        assert r.mesh.n_faces == bad.n_faces
    assert connected_components(split_nonmanifold(fin).mesh)[0] == 3
    assert connected_components(split_nonmanifold(hourglass).mesh)[0] == 2
    cap = bumpy_cap(4)
    same = split_nonmanifold(cap)                      # a manifold surface: unchanged
    assert np.array_equal(same.mesh.faces, cap.faces)
    assert np.array_equal(same.mesh.vertices, cap.vertices)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_split_nonmanifold_after_gluing_two_caps_on_an_edge(seed):
    """Two caps glued along one interior edge's vertices (a non-manifold edge with four
    faces): the split gives back two manifold sheets with every face in place."""
    from bemap.mesh import connected_components, require_manifold, split_nonmanifold

    a = bumpy_cap(3)
    rng = np.random.default_rng(seed)
    e = a.edges[rng.integers(len(a.edges))]
    b_faces = a.faces + a.n_vertices
    b_faces[b_faces == e[0] + a.n_vertices] = e[0]    # the second copy shares that edge
    b_faces[b_faces == e[1] + a.n_vertices] = e[1]
    V = np.vstack([a.vertices, a.vertices + np.array([0, 0, 1.0])])
    glued = TriMesh(V, np.vstack([a.faces, b_faces]))
    r = split_nonmanifold(glued)
    require_manifold(r.mesh)
    assert connected_components(r.mesh)[0] == 2
    # the two glued vertices come apart (a boundary vertex's fan, cut at the shared edge,
    # may come apart within its own cap too)
    assert r.mesh.n_vertices >= 2 * a.n_vertices


def test_a_disk_that_is_only_cut_open_is_mapped_with_a_hint():
    """A surface that is a disk only because an exporter cut it at its seams (Blender's UV
    sphere as PLY: 66 ears and an angle SD of 28.6 degrees, with no hint) is mapped as it
    is, with a warning that names --weld."""
    import warnings

    from scipy.sparse.csgraph import shortest_path

    from bemap.errors import CutSurfaceWarning
    from bemap.jobs import param_job
    from bemap.mesh import cut_seam
    from bemap.mesh.topology import edge_graph

    sphere = icosphere(2)
    top, bottom = int(np.argmax(sphere.vertices[:, 2])), int(np.argmin(sphere.vertices[:, 2]))
    _, pred = shortest_path(edge_graph(sphere), indices=top, return_predecessors=True)
    path = [bottom]
    while path[-1] != top:
        path.append(int(pred[path[-1]]))
    cut = cut_seam(sphere, path[::-1]).mesh     # a disk, cut along coincident edges
    cap = bumpy_cap(5)
    with pytest.warns(CutSurfaceWarning, match=r"--weld"):
        param_job(cut, "conformal")
    with warnings.catch_warnings():
        warnings.simplefilter("error", CutSurfaceWarning)
        param_job(cap, "conformal")


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(2, 60), d=st.integers(1, 3),
       near=st.booleans())
def test_the_grid_prefilter_never_misses_a_pair_the_kd_tree_finds(seed, n, d, near):
    """may_have_near_pairs is False only where cKDTree.query_pairs finds nothing; a pair
    planted within tol (on a cell wall or not) is always seen."""
    from scipy.spatial import cKDTree

    from bemap.mesh.weld import may_have_near_pairs

    rng = np.random.default_rng(seed)
    tol = 10.0 ** rng.uniform(-6, 0)
    P = rng.uniform(-1, 1, size=(n, d)) * rng.choice([1.0, 10 * tol])
    if near:   # a pair within tol, snapped to a cell wall of the unshifted grid sometimes
        P[1] = P[0] + rng.uniform(-1, 1, d) * tol / np.sqrt(d)
        if rng.random() < 0.5:
            P[0, 0] = np.floor(P[0, 0] / (2 * tol)) * 2 * tol
            P[1, 0] = P[0, 0] - 0.999 * tol / np.sqrt(d)
    found = len(cKDTree(P).query_pairs(tol)) > 0
    if found:
        assert may_have_near_pairs(P, tol)
    if not may_have_near_pairs(P, tol):
        assert not found


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(2, 40), d=st.integers(1, 3),
       spread=st.sampled_from([3, 1 << 20, 1 << 40]), dup=st.booleans())
def test_shared_cells_packed_or_not_agree_with_unique_rows(seed, n, d, spread, dup):
    """The cell test (one sort of packed keys where they fit in 62 bits, a lexsort
    where they do not: spans of 2^40 per axis) finds equal rows exactly when there are."""
    from bemap.mesh.weld import _shares_a_cell

    rng = np.random.default_rng(seed)
    keys = rng.integers(-spread, spread, size=(n, d), dtype=np.int64)
    if dup:
        keys[rng.integers(n)] = keys[0] if n > 1 and rng.random() < 0.9 else keys[-1]
    expected = len(np.unique(keys, axis=0)) < n
    assert _shares_a_cell(keys) == expected


def test_weld_candidates_on_a_clean_mesh_needs_no_kd_tree():
    """The CutSurfaceWarning check every map runs skips SciPy's spatial module on a mesh
    with no coincident vertices (it costs about 0.1-0.3 s to import)."""
    import subprocess
    import sys

    code = ("import sys, numpy as np\n"
            "from bemap.mesh import TriMesh\n"
            "from bemap.mesh.weld import weld_candidates\n"
            "i, j = np.meshgrid(np.arange(5.0), np.arange(5.0))\n"
            "V = np.c_[i.ravel(), j.ravel(), np.zeros(25)]\n"
            "q = np.array([[a, a + 1, a + 6] for a in range(24) if a % 5 < 4 and a < 19]"
            " + [[a, a + 6, a + 5] for a in range(24) if a % 5 < 4 and a < 19])\n"
            "print(weld_candidates(TriMesh(V, q)), 'scipy.spatial' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["0", "False"]
