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


def test_suzannes_head_opened_eye_to_eye_maps_equiareal_in_few_factorizations(assets):
    """Issue 33's slow case: Blender's Suzanne, her head (856 faces) cut along the shortest
    edge path from one eye socket to the other, so that one border runs round both; its
    equiareal map took 5.6 s where the conformal map took 0.27 s. Counted, not timed: the
    equiareal map factorizes at most 200 times (129 measured on 2026-12-22, 0.36 s) and
    is fold-free."""
    import warnings

    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    from bemap.io import read_mesh
    from bemap.mesh import keep_largest, weld
    from bemap.mesh.repair import split_along_path
    from bemap.mesh.topology import boundary_loops
    from bemap.mesh.weld import split_nonmanifold
    from bemap.parameterization import equiareal_disk_map

    folder, _ = assets
    head = keep_largest(weld(read_mesh(folder / "suzanne_nouv.obj")).mesh).mesh
    eyes = boundary_loops(head)
    assert head.n_faces == 856 and len(eyes) == 2
    E, V = head.edges, head.vertices
    w = np.linalg.norm(V[E[:, 0]] - V[E[:, 1]], axis=1)
    G = coo_matrix((np.r_[w, w], (np.r_[E[:, 0], E[:, 1]], np.r_[E[:, 1], E[:, 0]])),
                   shape=(len(V), len(V))).tocsr()
    dist, pred, _ = dijkstra(G, indices=eyes[0], return_predecessors=True, min_only=True)
    path = [int(eyes[1][np.argmin(dist[eyes[1]])])]
    while path[-1] not in set(eyes[0].tolist()):     # a walk of a few edges
        path.append(int(pred[path[-1]]))
    disk = split_nonmanifold(split_along_path(head, np.array(path[::-1])).mesh).mesh
    assert len(boundary_loops(disk)) == 1
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = equiareal_disk_map(disk)
    assert result.info["folds"] == 0
    assert result.info["factorizations"] <= 200
