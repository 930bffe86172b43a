"""Files made by Blender's own exporters (make_assets.py in real Blender): Suzanne, a UV
sphere, a cylinder, a plane with a hole and a quad grid, as OBJ with and without UVs, PLY,
STL and glb. Each maps fold-free with the options docs/meshes.md names, and `bemap metrics`
scores Blender's own UVs of each. Skips, with the reason, where Blender is absent."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from bemap.cli import main

HERE = Path(__file__).resolve().parent

#: the options that open each of Blender's primitives into disks (docs/meshes.md); PLY, STL
#: and glb are cut at Blender's UV seams and sharp edges, so every file is welded
OPTIONS = {
    "suzanne": ["--islands", "--fill-holes", "all", "--puncture", "--up=-z"],
    "uv_sphere": ["--puncture"],
    "cylinder": ["--puncture"],
    "plane_hole": ["--fill-holes"],
    "quad_grid": [],
}
KINDS = (".obj", "_nouv.obj", ".ply", ".stl", ".glb")


@pytest.fixture(scope="module")
def assets(tmp_path_factory):
    blender = shutil.which("blender")
    if blender is None:
        pytest.skip("blender is not installed here (.ci/run installs it)")
    tmp = tmp_path_factory.mktemp("exports")
    # Blender's glTF exporter needs numpy, which Debian's Blender lacks: lend it ours alone
    lend = tmp / "numpy_only"
    lend.mkdir()
    site = Path(np.__file__).resolve().parents[1]
    for name in ("numpy", "numpy.libs"):
        if (site / name).exists():
            (lend / name).symlink_to(site / name)
    env = {k: v for k, v in os.environ.items() if k != "VIRTUAL_ENV"}
    env["PYTHONPATH"] = str(lend)
    res = subprocess.run([blender, "-b", "--factory-startup", "--python",
                          str(HERE / "make_assets.py"), "--", str(tmp / "out")],
                         capture_output=True, text=True, timeout=600, env=env)
    report = tmp / "out" / "assets.json"
    assert report.is_file(), res.stdout[-2000:] + res.stderr[-2000:]
    return tmp / "out", json.loads(report.read_text())


@pytest.mark.parametrize("name", sorted(OPTIONS))
def test_each_blender_export_maps_fold_free_and_its_uvs_score(assets, name, tmp_path, capsys):
    folder, made = assets
    assert made["assets"][name]["files"] == [f"{name}{k}" for k in KINDS]
    for kind in KINDS:
        path = folder / f"{name}{kind}"
        out = tmp_path / f"{name}{kind}.obj"
        assert main(["param", str(path), "--weld", *OPTIONS[name], "-o", str(out), "--json",
                     "-q"]) == 0, (path.name, capsys.readouterr().err[-600:])
        rep = json.loads(capsys.readouterr().out)
        assert rep["folds"] == 0, (path.name, rep["folds"])
        if kind != "_nouv.obj" and kind != ".stl":      # the files that carry Blender's UVs
            assert main(["metrics", str(path), "--json"]) == 0, path.name
            score = json.loads(capsys.readouterr().out)
            assert score["faces_mapped"] == score["n_faces"] and score["angle_mean"] < 45
        # bemap's map scores against the file it came from, as Blender wrote it
        assert main(["metrics", str(path), "--uv", str(out), "--json"]) == 0, path.name
        score = json.loads(capsys.readouterr().out)
        assert score["folds"] == 0
        assert score["angle_mean"] == pytest.approx(rep["angle_mean"], rel=1e-3) or \
            score["faces_mapped"] < score["n_faces"]   # a puncture's fan is not in the map
