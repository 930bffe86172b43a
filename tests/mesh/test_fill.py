"""Hole filling: indices kept, patches recorded, faired (smooth), disks result."""

from __future__ import annotations

import numpy as np
import pytest

from bemap.errors import NotADiskError
from bemap.mesh import (
    TriMesh,
    boundary_loops,
    fill_holes,
    remove_unreferenced,
    require_disk,
)
from bemap.shapes import hemisphere, planar_disk


def _punch(mesh: TriMesh, centre: np.ndarray, radius: float) -> TriMesh:
    """Remove the faces whose centroid lies within `radius` of `centre`."""
    c = mesh.vertices[mesh.faces].mean(axis=1)
    keep = np.linalg.norm(c - centre, axis=1) > radius
    return remove_unreferenced(TriMesh(mesh.vertices, mesh.faces[keep])).mesh


def test_fill_keeps_indices_and_makes_a_disk():
    disk = planar_disk(12)
    holed = _punch(_punch(disk, np.array([0.4, 0.0, 0.0]), 0.2), np.array([-0.4, 0, 0]), 0.15)
    assert len(boundary_loops(holed)) == 3
    filled = fill_holes(holed)
    assert len(filled.filled_loops) == 2
    assert np.array_equal(filled.mesh.vertices[: holed.n_vertices], holed.vertices)
    assert np.array_equal(filled.mesh.faces[: holed.n_faces], holed.faces)
    assert filled.added_vertices[0] == holed.n_vertices
    assert filled.added_faces.size == filled.mesh.n_faces - holed.n_faces
    outer = require_disk(filled.mesh)
    assert np.array_equal(np.sort(outer), np.sort(boundary_loops(holed)[0]))
    # a planar hole is filled in its plane (the biharmonic patch reproduces the plane)
    assert np.allclose(filled.mesh.vertices[filled.added_vertices, 2], 0.0, atol=1e-9)


def test_patch_is_faired_not_flat_on_a_curved_surface():
    """On a hemisphere the patch bulges like the sphere instead of a flat cap."""
    sphere = hemisphere(14)
    top = np.array([0.0, 0.0, 1.0])
    holed = _punch(sphere, top, 0.35)
    filled = fill_holes(holed)
    new = filled.mesh.vertices[filled.added_vertices]
    rim_z = holed.vertices[filled.filled_loops[0], 2].mean()
    assert new[:, 2].max() > rim_z + 0.02           # not a flat fan at the rim height
    r = np.linalg.norm(new, axis=1)
    assert np.abs(r - 1.0).max() < 0.05             # close to the sphere it continues


def test_outer_vertex_picks_the_loop_to_keep():
    disk = planar_disk(10)
    holed = _punch(disk, np.array([0.3, 0.2, 0.0]), 0.25)
    inner = boundary_loops(holed)[1]
    filled = fill_holes(holed, outer_vertex=int(inner[0]))
    assert set(require_disk(filled.mesh).tolist()) == set(inner.tolist())
    with pytest.raises(NotADiskError, match="is on none"):
        fill_holes(holed, outer_vertex=0)


def test_closed_mesh_is_refused(tetrahedron):
    with pytest.raises(NotADiskError, match="closed"):
        fill_holes(tetrahedron)


def _disk_with_polygon_hole(k: int) -> TriMesh:
    """A planar disk (Delaunay) with a hole whose loop is the regular k-gon at radius 0.25."""
    from bemap.shapes import triangulate

    inner = 0.25 * np.exp(2j * np.pi * np.arange(k) / k)
    rings = [r * np.exp(2j * np.pi * (np.arange(m) + 0.5 * (i % 2)) / m)
             for i, (r, m) in enumerate([(0.45, 10), (0.7, 16), (1.0, 24)])]
    z = np.concatenate([inner, *rings])
    P = np.column_stack([z.real, z.imag])
    F = triangulate(P)
    centroid = np.abs(z[F].mean(axis=1))
    keep = centroid > 0.25 * np.cos(np.pi / k) * 0.99
    return remove_unreferenced(TriMesh(np.column_stack([P, np.zeros(len(P))]), F[keep])).mesh


@pytest.mark.parametrize("k", range(3, 9))
def test_small_holes_of_three_to_eight_vertices(k):
    holed = _disk_with_polygon_hole(k)
    loops = boundary_loops(holed)
    assert len(loops) == 2 and sorted(len(lp) for lp in loops)[0] == k
    filled = fill_holes(holed)
    assert [len(lp) for lp in filled.filled_loops] == [k]
    require_disk(filled.mesh)
    assert np.array_equal(filled.mesh.faces[: holed.n_faces], holed.faces)
    # a planar hole is filled in its plane
    assert np.allclose(filled.mesh.vertices[:, 2], 0.0, atol=1e-9)
