"""The examples of docs/meshes.md and of the README's "Meshes as tools export them" run as
written, on files of the names they use made here: a surface exported split at its UV seams
(as Blender's glTF and PLY exports are), a scene of several such pieces, a head with two eye
holes and an 'ant' of closed parts."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bemap.io import write_mesh
from bemap.mesh import TriMesh
from bemap.mesh.repair import keep_faces
from bemap.shapes import bumpy_cap
from tests.mesh.test_puncture import icosphere
from tests.mesh.test_weld import split_by_groups

ROOT = Path(__file__).resolve().parents[1]


def _bash_blocks(path: Path) -> list[str]:
    return re.findall(r"```bash\n(.*?)```", path.read_text(encoding="utf-8"), re.S)


def _glb(path: Path, mesh: TriMesh, uv: np.ndarray) -> None:
    trimesh = pytest.importorskip("trimesh")
    tm = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False,
                         visual=trimesh.visual.TextureVisuals(
                             uv=uv, material=trimesh.visual.material.SimpleMaterial()))
    tm.export(path)


def _exported(mesh: TriMesh, groups: int, seed: int) -> tuple[TriMesh, np.ndarray]:
    """`mesh` cut into `groups` UV islands, as an exporter writes it: split vertices, each
    island's UVs its own planar projection, islands side by side in [0, 1]^2."""
    g = np.random.default_rng(seed).integers(0, groups, mesh.n_faces)
    cut = split_by_groups(mesh, g)
    island = np.zeros(cut.n_vertices, dtype=np.int64)
    island[cut.faces.ravel()] = np.repeat(g, 3)
    xy = cut.vertices[:, :2]
    xy = (xy - xy.min(axis=0)) / np.ptp(xy, axis=0).max()
    uv = np.column_stack([(xy[:, 0] + island) / groups, xy[:, 1]]) * 0.95
    return cut, uv


@pytest.fixture
def exported_files(tmp_path):
    model, uv = _exported(bumpy_cap(6), 3, 0)
    _glb(tmp_path / "model.glb", model, uv)
    a, b = bumpy_cap(5), bumpy_cap(4, height=0.3)
    scene = TriMesh(np.vstack([a.vertices, b.vertices + np.array([3.0, 0, 0])]),
                    np.vstack([a.faces, b.faces + a.n_vertices]))
    cut, uv = _exported(scene, 2, 1)
    _glb(tmp_path / "scene.glb", cut, uv)
    sphere = icosphere(3)
    eyes = [int(np.argmax(sphere.vertices[:, 1] - 0.3 * sphere.vertices[:, 0])),
            int(np.argmax(sphere.vertices[:, 1] + 0.3 * sphere.vertices[:, 0]))]
    head = keep_faces(sphere, ~np.isin(sphere.faces, eyes).any(axis=1)).mesh
    write_mesh(tmp_path / "head.ply", head, double=True)
    s1, s2 = icosphere(2), icosphere(1)
    ant = TriMesh(np.vstack([s1.vertices, 0.5 * s2.vertices + np.array([2.0, 0, 0])]),
                  np.vstack([s1.faces, s2.faces + s1.n_vertices]))
    write_mesh(tmp_path / "ant.ply", ant, double=True)
    return tmp_path


def _run_block(block: str, cwd: Path) -> None:
    env = dict(os.environ, MPLBACKEND="Agg", BEMAP_CACHE=str(cwd / "cache"))
    for line in block.splitlines():
        argv = shlex.split(line, comments=True)
        if not argv:
            continue
        assert argv[0] == "bemap", line
        out = subprocess.run([sys.executable, "-m", "bemap", *argv[1:]], cwd=cwd, env=env,
                             capture_output=True, text=True, timeout=600)
        assert out.returncode == 0, f"{line} -> {out.returncode}: {out.stderr[-800:]}"


def test_the_meshes_page_runs_as_written(exported_files):
    (block,) = _bash_blocks(ROOT / "docs" / "meshes.md")
    _run_block(block, exported_files)
    for name in ("model.obj", "atlas.obj", "head.obj", "ant.obj"):
        assert (exported_files / name).is_file(), name


def test_the_readmes_export_block_is_the_meshes_page_block():
    readme = _bash_blocks(ROOT / "README.md")
    (page,) = _bash_blocks(ROOT / "docs" / "meshes.md")
    assert page in readme            # the README shows the page's block, run above


def _bemap_lines() -> list[tuple[str, str]]:
    """Every ``bemap ...`` line of every bash block of the docs pages and the README."""
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
    out = []
    for page in pages:
        for block in _bash_blocks(page):
            for line in block.splitlines():
                argv = shlex.split(line, comments=True)
                if argv and argv[0] == "bemap":
                    out.append((page.relative_to(ROOT).as_posix(), line))
    return out


@pytest.mark.parametrize(("page", "line"), _bemap_lines())
def test_every_documented_command_line_parses(page, line):
    """Each documented command names options that exist, in a combination the parser takes
    (the pages whose inputs are the shared scans cannot all run here; meshes.md and the
    README run above and in tests/test_readme.py)."""
    from bemap.cli import build_parser

    argv = shlex.split(line, comments=True)[1:]
    try:
        build_parser().parse_args(argv)
    except SystemExit as exc:           # argparse: 0 for --help, 2 for a usage error
        assert exc.code == 0, f"{page}: {line}"


def test_the_guides_puncture_and_seam_examples_run(tmp_path):
    """docs/guide.md's closed-surface blocks, on a closed head of the names they use."""
    from scipy.sparse.csgraph import shortest_path

    from bemap.mesh.topology import edge_graph

    head = icosphere(4)
    write_mesh(tmp_path / "head.ply", head, double=True)
    top, bottom = int(np.argmax(head.vertices[:, 1])), int(np.argmin(head.vertices[:, 1]))
    _, pred = shortest_path(edge_graph(head), indices=top, return_predecessors=True)
    path = [bottom]
    while path[-1] != top:
        path.append(int(pred[path[-1]]))
    (tmp_path / "seam.txt").write_text(" ".join(map(str, path[::-1])))
    blocks = [b for b in _bash_blocks(ROOT / "docs" / "guide.md") if "head.ply" in b]
    assert len(blocks) == 2
    for block in blocks:
        _run_block(block, tmp_path)
