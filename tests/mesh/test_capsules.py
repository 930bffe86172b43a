"""bemap.shapes.capsules, starfish and tree: planar unions of capsules, the crowded hard shapes."""

from __future__ import annotations

import numpy as np
import pytest

from bemap.mesh import boundary_loops
from bemap.shapes import capsules, starfish, tree


def _distance_to_union(P, seg, radii):
    a, b = seg[:, 0], seg[:, 1]
    ab = b - a
    t = np.clip(np.einsum("nkd,kd->nk", P[:, None] - a, ab) / np.maximum((ab * ab).sum(1), 1e-300),
                0, 1)
    d = np.linalg.norm(P[:, None] - (a + t[..., None] * ab), axis=2)
    return (d - radii).min(axis=1)


def test_a_starfish_is_one_disk_filling_its_capsules():
    m = starfish(4, 1.0, 0.2, spacing=0.05)
    (loop,) = boundary_loops(m)
    assert m.euler_characteristic == 1
    ang = 2 * np.pi * np.arange(4) / 4 + np.pi / 2
    u = np.column_stack([np.cos(ang), np.sin(ang)])
    seg = np.concatenate([np.zeros((1, 2, 2)), np.stack([0.5 * u, 2.0 * u], axis=1)])
    radii = np.r_[1.0, np.full(4, 0.2)]
    # the rim lies on the capsules' outline (within a spacing at the arms' concave feet,
    # where the trimmed triangulation cuts the corner), everything else inside it
    phi = _distance_to_union(m.vertices[:, :2], seg, radii)
    assert np.abs(phi[loop]).max() < 0.6 * 0.05
    assert np.mean(np.abs(phi[loop]) < 1e-9) > 0.95
    assert phi.max() < 1e-9
    # the arm tips are where the arms end, 3 units out
    assert np.isclose(np.linalg.norm(m.vertices[:, :2], axis=1).max(), 2.2)
    # the surface is inflated: height 0 on the rim, max (r^2 - d^2) / 2r inside
    on_rim = np.abs(phi) < 1e-9
    assert np.abs(m.vertices[on_rim, 2]).max() < 1e-9
    assert np.isclose(m.vertices[:, 2].max(), 0.5, atol=0.01)
    # edges near the asked spacing
    L = np.linalg.norm(m.vertices[m.faces[:, [1, 2, 0]], :2] - m.vertices[m.faces, :2], axis=2)
    assert 0.03 < np.median(L) < 0.07


def test_a_tree_branches_and_stays_a_disk():
    m = tree(2, radius=0.2, spacing=0.04)
    assert m.euler_characteristic == 1 and len(boundary_loops(m)) == 1
    top = m.vertices[:, 1].max()
    assert top > 1.0 + 0.75 + 0.5   # trunk, then two generations up


def test_capsules_that_enclose_a_hole_are_refused():
    # four bars around a square: their union is an annulus, not a disk
    c = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], dtype=float)
    seg = np.stack([c, np.roll(c, -1, axis=0)], axis=1)
    with pytest.raises(ValueError, match="do not make one disk"):
        capsules(seg, np.full(4, 0.2), spacing=0.05)


def test_capsules_too_thin_for_the_spacing_are_refused():
    with pytest.raises(ValueError, match="each >= 2 spacing"):
        capsules(np.zeros((1, 2, 2)), np.array([0.05]), spacing=0.05)
