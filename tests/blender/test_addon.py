"""bemap's Blender add-on in real Blender (background mode): installed from its zip, run on
the Lion, a quad mesh and a UV sphere with and without a seam, and rendered.

Skips, with the reason, where Blender is absent (``.ci/run`` installs Debian's).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import bemap
from bemap.cli import main

HERE = Path(__file__).resolve().parent
LION = HERE.parent / "data" / "chinese_lion.ply"


@pytest.fixture(scope="module")
def addon(tmp_path_factory):
    # $BEMAP_BLENDER_PYTHON: a Python with Blender as a module (pip's `bpy`, e.g. 4.2) runs the
    # same cases in that Blender instead of the `blender` program
    blender = os.environ.get("BEMAP_BLENDER_PYTHON") or shutil.which("blender")
    if blender is None:
        pytest.skip("blender is not installed here (.ci/run installs it)")
    tmp = tmp_path_factory.mktemp("addon")
    assert main(["blender-addon", "-o", str(tmp / "bemap_addon.zip"), "-q"]) == 0
    return blender, tmp


def _run(addon, case: str, *extra: str, zip_name: str = "bemap_addon.zip",
         scripts: str = "scripts") -> dict:
    blender, tmp = addon
    out = tmp / f"{case}.json"
    env = {"BLENDER_USER_CONFIG": str(tmp / "config"),
           "BLENDER_USER_SCRIPTS": str(tmp / scripts)}   # the user's Blender untouched
    launch = [blender] if os.environ.get("BEMAP_BLENDER_PYTHON") else \
        [blender, "-b", "--factory-startup", "--python"]
    # bemap reaches Blender only the add-on's ways: no PYTHONPATH, and no activated virtual
    # environment (Debian's Blender runs the first python3 on PATH, which would be the
    # venv's, with its editable bemap)
    base = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    venv = os.environ.get("VIRTUAL_ENV")
    if venv:
        base["PATH"] = os.pathsep.join(p for p in base.get("PATH", "").split(os.pathsep)
                                       if not Path(p).resolve().is_relative_to(Path(venv)))
    res = subprocess.run([*launch,
                          str(HERE / "run_addon.py"), "--", str(tmp / zip_name), case,
                          str(out), *extra], capture_output=True, text=True, timeout=600,
                         env={**base, **env})
    assert out.is_file(), res.stdout[-3000:] + res.stderr[-3000:]
    return json.loads(out.read_text())


def _texture_uv(mesh: bemap.TriMesh) -> np.ndarray:
    """bemap's balanced map in texture space, of the surface as Blender holds it (float32
    positions: the rounding alone moves the Lion's map by 5e-6)."""
    held = bemap.TriMesh(mesh.vertices.astype(np.float32).astype(np.float64), mesh.faces)
    return (bemap.balanced_disk_map(held).uv + 1.0) / 2.0


def test_the_addon_installs_and_unwraps_the_lion_as_bemap_does(addon):
    mesh = bemap.read_mesh(LION)
    np.savez(addon[1] / "lion.npz", vertices=mesh.vertices, faces=mesh.faces)
    r = _run(addon, "lion", str(addon[1] / "lion.npz"))
    assert r["registered"] and r["result"] == ["FINISHED"], r
    assert r["unchanged"] and r["n_polygons"] == mesh.n_faces   # the mesh itself untouched
    uv = np.array(r["corner_uv"])
    want = _texture_uv(mesh)[np.array(r["corner_vertex"])]
    assert np.abs(uv - want).max() < 1e-6                       # every corner, as bemap maps


@pytest.mark.filterwarnings("ignore:2 boundary vertices have no interior neighbour")
def test_quads_go_through_a_triangulated_copy_and_keep_their_corners(addon):
    n = 13                                    # a quad mesh: a bumpy square grid
    x, y = np.meshgrid(np.linspace(-1, 1, n), np.linspace(-1, 1, n))
    V = np.column_stack([x.ravel(), y.ravel(), 0.3 * np.sin(2 * x.ravel()) * np.cos(y.ravel())])
    i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1))
    a = (j * n + i).ravel()
    quads = np.column_stack([a, a + 1, a + n + 1, a + n])
    np.savez(addon[1] / "quads.npz", vertices=V, faces=quads)
    r = _run(addon, "quads", str(addon[1] / "quads.npz"))
    assert r["result"] == ["FINISHED"] and r["unchanged"] and r["n_polygons"] == len(quads)
    # Blender's own triangulation of the quads (its loop triangles), in its order (face
    # order matters: it picks the mass centre)
    corner_vertex = np.array(r["corner_vertex"])
    tris = corner_vertex[np.array(r["loop_triangles"])]
    want = _texture_uv(bemap.TriMesh(V, tris))[corner_vertex]
    assert np.abs(np.array(r["corner_uv"]) - want).max() < 1e-6


def test_a_closed_selection_is_refused_and_a_seam_opens_it(addon):
    r = _run(addon, "sphere")
    (refused,) = r["refused"]
    assert "closed surface" in refused and "Mark Seam" in refused, refused
    assert r["seams"] > 0 and r["result"] == ["FINISHED"] and r["changed"], r
    uv = np.array(r["uv"])
    assert 0.0 <= uv.min() and uv.max() <= 1.0
    # one undo step restores the UVs from before, still in Edit Mode; redo brings them back
    assert r["undone"] is True and r["undo_mode"] == "EDIT" and r["redone"] is True, r


def test_blender_renders_the_checker_through_the_new_uvs(addon):
    import matplotlib.image as mpimg

    mesh = bemap.read_mesh(LION)
    np.savez(addon[1] / "lion.npz", vertices=mesh.vertices, faces=mesh.faces)
    png = addon[1] / "render.png"
    r = _run(addon, "render", str(addon[1] / "lion.npz"), str(png))
    assert r["result"] == ["FINISHED"]
    img = mpimg.imread(png)[..., :3]
    sky = np.abs(img - img[0, 0]).sum(-1) < 0.05
    lum = img.mean(-1)
    assert (~sky).mean() > 0.1
    assert (lum[~sky] < 0.15).mean() > 0.2 and (lum[~sky] > 0.5).mean() > 0.2   # the checker


def test_the_install_button_puts_bemap_into_blenders_python(addon):
    """Preferences > Install bemap with pip: pip run by Blender's own interpreter, into
    Blender's user modules folder; bemap then imports from there and unwraps. The zip's
    environment holds only bemap's dependencies, so bemap can come from nowhere else."""
    import numpy

    from bemap.cli._blender import default_requirement

    repo = HERE.parents[1]
    site = str(Path(numpy.__file__).resolve().parents[1])
    if (Path(site) / "bemap" / "__init__.py").is_file():
        pytest.skip("bemap is installed in the dependencies' folder itself (not editable)")
    assert main(["blender-addon", "-o", str(addon[1] / "deps_only.zip"), "-q",
                 "--site-packages", site]) == 0
    spec = default_requirement()          # the checkout bemap was installed from, or a version
    assert spec == f"bemap=={bemap.__version__}" or \
        'name = "bemap"' in (Path(spec) / "pyproject.toml").read_text()
    # --no-deps: the dependencies are in the zip's environment (and this keeps it offline but
    # for pip's build backend)
    r = _run(addon, "pip", f"--no-deps {repo}", zip_name="deps_only.zip", scripts="pip")
    assert r["before"] == default_requirement()               # what the zip recorded
    assert r["imported_before"] is False, r
    (failed,) = r["failed"]                                   # pip's own reason, one line
    assert "could not install" in failed and "no-such-package-bemap" in failed, failed
    assert r["install"] == ["FINISHED"], r
    assert Path(r["bemap_file"]).is_relative_to(addon[1] / "pip" / "modules"), r["bemap_file"]
    assert r["result"] == ["FINISHED"], r
    uv = np.array(r["uv"])
    assert 0.0 <= uv.min() and uv.max() <= 1.0 and uv.std() > 0.1


def _islands_of(corner_vertex: np.ndarray, corner_uv: np.ndarray, tris: np.ndarray) -> list:
    """The UV islands of a Blender mesh: triangles joined where corners agree in vertex and UV."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    key = np.column_stack([corner_vertex, np.round(corner_uv, 7)])
    _, node = np.unique(key, axis=0, return_inverse=True)
    node = node.ravel()
    T = node[tris]
    n = int(node.max()) + 1
    g = coo_matrix((np.ones(2 * len(T)), (np.r_[T[:, 0], T[:, 1]], np.r_[T[:, 1], T[:, 2]])),
                   shape=(n, n))
    _, lab = connected_components(g, directed=False)
    return [tris[lab[T[:, 0]] == k] for k in np.unique(lab[T[:, 0]])]


def test_suzanne_with_a_seam_unwraps_in_one_call_packed_without_overlap(addon):
    """Blender's Suzanne (a head with two eye sockets, and two eyes) and a seamed sphere in
    Edit Mode together: refused while the head has two borders, the artist told what to do;
    with a seam joining the sockets every island of both objects is mapped in one call and
    packed by Blender's packer without overlap; nothing selected cancels; a pinned island
    is left alone and the report says so."""
    r = _run(addon, "suzanne")
    level, text = r["reports_before_seam"][-1]
    assert level == "WARNING" and "2 borders" in text and "mark seams" in text, text
    assert r["seams"] > 0
    assert r["nothing_selected"] == ["CANCELLED"]
    assert "nothing is selected" in r["reports_nothing"][0][1]
    assert r["result"] == ["FINISHED"] and r["unchanged"], r
    (info,) = r["reports"]
    assert info[0] == "INFO" and "4 islands on 2 objects unwrapped and packed" in info[1], info
    boxes = []
    for key, n_islands in (("suzanne", 3), ("sphere", 1)):
        o = r[key]
        uv = np.array(o["corner_uv"])
        isl = _islands_of(np.array(o["corner_vertex"]), uv, np.array(o["loop_triangles"]))
        assert len(isl) == n_islands, (key, len(isl))
        for tris in isl:
            p = uv[tris.ravel()]
            boxes.append((p.min(axis=0), p.max(axis=0)))
            # each island a fold-free map: every triangle turns the same way
            a, b, c = uv[tris[:, 0]], uv[tris[:, 1]], uv[tris[:, 2]]
            d = (b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]
            assert (d > 0).all() or (d < 0).all(), key
    lo = np.array([b[0] for b in boxes])
    hi = np.array([b[1] for b in boxes])
    assert lo.min() >= -1e-6 and hi.max() <= 1 + 1e-6
    for i in range(len(boxes)):          # Blender packs the islands' boxes apart
        for j in range(i):
            apart = (lo[i] >= hi[j] - 1e-6) | (lo[j] >= hi[i] - 1e-6)
            assert apart.any(), (i, j)
    assert r["pinned_result"] == ["FINISHED"] and r["pinned_corner_kept"]
    assert any(level == "WARNING" and "pinned UVs and was left alone" in text
               for level, text in r["pinned_reports"])


def test_islands_too_small_for_bemap_get_tuttes_embedding(addon):
    """A four-triangle pyramid (one inner vertex), a cylinder's 256-gon cap (none) and a
    one-ring strip (none): bemap's maps need three inner vertices, so the add-on lays them
    out by Tutte's embedding, which never folds, and says so in the artist's words (it once
    said 'Definition 3.1 iii ... select fewer faces', and the cap's own fan had zero-area
    triangles)."""
    r = _run(addon, "small")
    for name, res in r["small"].items():
        assert res["result"] == ["FINISHED"], (name, res["reports"])
        assert any("Tutte's embedding" in text for _, text in res["reports"]), name
        assert not any("Definition" in text for _, text in res["reports"]), name
        uv = np.array(res["corner_uv"])
        mapped = np.array(res["loop_triangles"])          # the selected faces' triangles
        assert np.abs(uv[mapped] - 0.5).max() <= 0.5 + 1e-9
        a, b, c = uv[mapped[:, 0]], uv[mapped[:, 1]], uv[mapped[:, 2]]
        d = (b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]
        assert len(mapped) and ((d > 0).all() or (d < 0).all()), name


@pytest.mark.skipif(os.environ.get("BEMAP_TEST_FULL_PIP") != "1",
                    reason="downloads bemap's dependencies (about 300 MB, MKL's among them) "
                           "into Blender's Python: set BEMAP_TEST_FULL_PIP=1 (.ci/run does)")
def test_the_install_button_with_every_dependency_gives_a_working_solver(addon):
    """The Install button as an artist presses it: bemap and every dependency from the
    package index into Blender's modules folder with pip --target, which leaves out MKL's
    runtime (the MKL wheel's lib/ files). bemap then runs PARDISO where an MKL runtime is
    reachable from Blender's Python (its prefix's lib: here Debian's Blender may run the
    Python first on PATH) and SciPy's solver where none is (a stock Blender; the fallback
    itself is tests/solvers' test), and the first unwrap works either way instead of an
    ImportError."""
    repo = HERE.parents[1]
    assert main(["blender-addon", "-o", str(addon[1] / "bare.zip"), "-q",
                 "--site-packages", ""]) == 0
    r = _run(addon, "pip", str(repo), zip_name="bare.zip", scripts="full")
    assert r["install"] == ["FINISHED"], r
    assert Path(r["bemap_file"]).is_relative_to(addon[1] / "full" / "modules"), r["bemap_file"]
    assert r["backends"][-1] == "scipy" and r["result"] == ["FINISHED"], r
    assert set(r["backends"]) <= {"pardiso", "scipy"}
    uv = np.array(r["uv"])
    assert 0.0 <= uv.min() and uv.max() <= 1.0 and uv.std() > 0.1
