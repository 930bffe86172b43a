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
    res = subprocess.run([*launch,
                          str(HERE / "run_addon.py"), "--", str(tmp / zip_name), case,
                          str(out), *extra], capture_output=True, text=True, timeout=600,
                         env={**{k: v for k, v in os.environ.items() if k != "PYTHONPATH"},
                              **env})   # bemap reaches Blender only the add-on's ways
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
    # the add-on's fans, polygon by polygon (face order matters: it picks the mass centre)
    tris = np.stack([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]], axis=1).reshape(-1, 3)
    want = _texture_uv(bemap.TriMesh(V, tris))[np.array(r["corner_vertex"])]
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
