"""Mesh fixtures grouped by the property they have or violate."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bemap.mesh import TriMesh
from bemap.shapes import bumpy_cap, hemisphere, planar_disk

SHARED_MESHES = Path(__file__).resolve().parents[1].parent / "shared" / "meshes"


#: small permissively licensed real meshes shipped with the tests (credits in CREDITS.md)
BUNDLED = Path(__file__).resolve().parent / "data"


def shared_mesh(relpath: str) -> Path:
    """Path of a real mesh in ../shared/meshes (or its copy in tests/data), else skip the
    test with the reason."""
    path = SHARED_MESHES / relpath
    if path.is_file():
        return path
    bundled = BUNDLED / Path(relpath).name
    if bundled.is_file():
        return bundled
    pytest.skip(f"real mesh {relpath} not available ({SHARED_MESHES} is absent)")


@pytest.fixture
def square_disk() -> TriMesh:
    """A 5x5 grid of the unit square, split into 32 triangles (a Delaunay disk)."""
    x, y = np.meshgrid(np.linspace(0, 1, 5), np.linspace(0, 1, 5))
    V = np.column_stack([x.ravel(), y.ravel(), np.zeros(25)])
    idx = np.arange(25).reshape(5, 5)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    F = np.vstack([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    return TriMesh(V, F)


@pytest.fixture(params=["planar", "cap", "hemisphere"])
def disk_mesh(request) -> TriMesh:
    return {"planar": lambda: planar_disk(6, jitter=0.2),
            "cap": lambda: bumpy_cap(7),
            "hemisphere": lambda: hemisphere(6)}[request.param]()


@pytest.fixture
def annulus() -> TriMesh:
    """A ring: two boundary loops."""
    t = np.linspace(0, 2 * np.pi, 9)[:-1]
    V = np.vstack([np.column_stack([np.cos(t), np.sin(t)]),
                   np.column_stack([2 * np.cos(t), 2 * np.sin(t)])])
    i = np.arange(8)
    j = (i + 1) % 8
    F = np.vstack([np.column_stack([i, j + 8, j]), np.column_stack([i, i + 8, j + 8])])
    return TriMesh(np.column_stack([V, np.zeros(16)]), F)


@pytest.fixture
def tetrahedron() -> TriMesh:
    """A closed surface."""
    V = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]
    return TriMesh(V, [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])


@pytest.fixture
def fin() -> TriMesh:
    """Three triangles on one edge: not edge-manifold."""
    V = [[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, -1, 0], [0.5, 0, 1]]
    return TriMesh(V, [[0, 1, 2], [1, 0, 3], [0, 1, 4]])


@pytest.fixture
def hourglass() -> TriMesh:
    """Two triangles touching at vertex 0 only: vertex non-manifold."""
    V = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [-1, 0, 0], [-1, -1, 0]]
    return TriMesh(V, [[0, 1, 2], [0, 3, 4]])


@pytest.fixture
def closed_fan_hourglass() -> TriMesh:
    """Two closed fans (two pyramids) sharing their apex: pinched interior vertex."""
    t = np.linspace(0, 2 * np.pi, 5)[:-1]
    ring = np.column_stack([np.cos(t), np.sin(t), np.ones(4)])
    V = np.vstack([[0, 0, 0], ring, ring * [1, 1, -1]])
    i = np.arange(4)
    j = (i + 1) % 4
    F = np.vstack([np.column_stack([np.zeros(4, int), 1 + i, 1 + j]),
                   np.column_stack([np.zeros(4, int), 5 + j, 5 + i])])
    return TriMesh(V, F)


@pytest.fixture
def flipped_face(square_disk) -> TriMesh:
    F = square_disk.faces.copy()
    F[3] = F[3][::-1]
    return TriMesh(square_disk.vertices, F)


@pytest.fixture
def two_components(square_disk) -> TriMesh:
    V = np.vstack([square_disk.vertices, square_disk.vertices + np.array([3.0, 0.0, 0.0])])
    F = np.vstack([square_disk.faces, square_disk.faces + 25])
    return TriMesh(V, F)


@pytest.fixture
def torus_with_hole() -> TriMesh:
    """A torus grid with one face removed: one boundary loop but a handle (chi = -1)."""
    k = 6
    u, v = np.meshgrid(np.arange(k), np.arange(k), indexing="ij")
    a, b = 2 * np.pi * u.ravel() / k, 2 * np.pi * v.ravel() / k
    V = np.column_stack([(2 + np.cos(b)) * np.cos(a), (2 + np.cos(b)) * np.sin(a), np.sin(b)])
    idx = np.arange(k * k).reshape(k, k)
    p, q = idx, np.roll(idx, -1, axis=0)
    r, s = np.roll(q, -1, axis=1), np.roll(idx, -1, axis=1)
    F = np.vstack([np.column_stack([p.ravel(), q.ravel(), r.ravel()]),
                   np.column_stack([p.ravel(), r.ravel(), s.ravel()])])
    return TriMesh(V, F[1:])


@pytest.fixture
def face_dir(tmp_path, monkeypatch):
    """bemap's own visemes written as files with a manifest and a landmark file (the cache
    in the test's own folder)."""
    pytest.importorskip("pypinyin")
    import json

    from bemap.applications.broadcast import ARTICULATION, face_surface
    from bemap.io import write_mesh

    monkeypatch.setenv("BEMAP_CACHE", str(tmp_path / "cache"))
    sets = {}
    for k, name in enumerate(ARTICULATION):
        f = face_surface(name, rings=12 + k, rng=k)
        write_mesh(tmp_path / f"{name}.ply", f.mesh)
        sets[name] = {"features": f.landmarks.tolist()}
    (tmp_path / "lm.json").write_text(json.dumps(sets))
    shapes = {name: f"{name}.ply" for name in ARTICULATION if name != "neutral"}
    (tmp_path / "faces.json").write_text(json.dumps(
        {"neutral": "neutral.ply", "landmarks": "lm.json", "shapes": shapes}))
    return tmp_path
