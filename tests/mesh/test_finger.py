"""bemap.shapes.finger: the first of the hard shapes (a long thin tube on a disk)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import bemap
from bemap.mesh import boundary_loops
from bemap.shapes import finger


@pytest.mark.parametrize(("length", "radius"), [(1.0, 0.2), (4.0, 0.1)])
def test_a_finger_is_a_disk_of_the_asked_shape(length, radius):
    m = finger(length, radius, segments=32)
    (loop,) = boundary_loops(m)                          # one disk, its rim the unit circle
    assert len(loop) == 32 and np.allclose(np.linalg.norm(m.vertices[loop, :2], axis=1), 1.0)
    assert np.isclose(m.vertices[:, 2].max(), length + radius)      # the tip
    rho = np.linalg.norm(m.vertices[:, :2], axis=1)
    tube = (m.vertices[:, 2] > 2 * radius) & (m.vertices[:, 2] < length)
    assert np.allclose(rho[tube], radius)                # the tube's wall
    assert m.n_faces == 2 * m.n_vertices - len(loop) - 2  # Euler: a disk
    # near-square cells below the tip (its fan to the pole is a UV sphere's: thin)
    L = np.linalg.norm(m.vertices[m.faces[:, [1, 2, 0]]] - m.vertices[m.faces], axis=2)
    below = m.vertices[m.faces, 2].max(axis=1) < length
    assert (L.max(axis=1) / L.min(axis=1))[below].max() < 3.0
    # oriented as one surface: every interior edge is walked once each way
    H = np.stack([m.faces, np.roll(m.faces, -1, axis=1)], axis=-1).reshape(-1, 2)
    assert len({tuple(h) for h in H.tolist()}) == len(H)


def test_the_maps_of_a_finger_are_fold_free_and_report_why_they_stopped():
    m = finger(2.0, 0.2, segments=32)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for fn in (bemap.conformal_disk_map, bemap.equiareal_disk_map):
            r = fn(m)
            assert bemap.distortion_summary(m, r.uv)["folds"] == 0
            assert isinstance(r.info.get("stop"), str)
    with pytest.raises(ValueError, match="radius"):
        finger(1.0, 0.6)


@pytest.mark.parametrize(("length", "radius"), [(1.0, 0.2), (2.0, 0.2), (4.0, 0.2)])
def test_the_conformal_map_of_a_finger_is_as_good_as_the_exact_one(length, radius):
    """The analytic oracle: the surface of revolution's exact conformal map, sampled at the
    vertices, has the mesh's own angle distortion (it grows with length / radius: the tube's
    triangles turn in the image); bemap's discrete conformal map is no worse, fold-free."""
    from bemap.shapes import finger_conformal_uv

    m = finger(length, radius)
    exact = bemap.distortion_summary(m, finger_conformal_uv(m.vertices, length, radius))
    assert exact["folds"] == 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        got = bemap.distortion_summary(m, bemap.conformal_disk_map(m).uv)
    assert got["folds"] == 0 and got["angle_mean"] <= 1.01 * exact["angle_mean"], (got, exact)
