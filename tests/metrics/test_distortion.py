from __future__ import annotations

import numpy as np
import pytest

from bemap.errors import InvalidMeshArrayError
from bemap.mesh import TriMesh
from bemap.metrics import (
    angle_distortion,
    area_ratios,
    distortion_summary,
    folded_faces,
    triangle_quality,
)


def test_identity_map_has_no_distortion(square_disk):
    uv = square_disk.vertices[:, :2] * 3.0 + 1.0  # a similarity: still no distortion
    s = distortion_summary(square_disk, uv)
    assert s["angle_mean"] == pytest.approx(0.0, abs=1e-10)
    assert np.allclose(area_ratios(square_disk, uv), 1.0)
    assert s["folds"] == 0 and s["area_sd"] == pytest.approx(0.0, abs=1e-12)


def test_anisotropic_stretch_distorts_angles_not_area_ratios(square_disk):
    uv = square_disk.vertices[:, :2] * [2.0, 1.0]
    assert angle_distortion(square_disk, uv).max() > 10.0
    assert np.allclose(area_ratios(square_disk, uv), 1.0)


def test_mirror_is_not_folded_but_one_flipped_face_is(square_disk):
    uv = square_disk.vertices[:, :2] * [-1.0, 1.0]
    assert folded_faces(square_disk, uv).size == 0
    uv2 = square_disk.vertices[:, :2].copy()
    uv2[6] = [0.6, 0.6]  # push an interior vertex past its neighbours
    assert folded_faces(square_disk, uv2).size > 0


def test_equilateral_triangle_has_zero_quality_measure():
    V = np.array([[0, 0, 0], [1, 0, 0], [0.5, np.sqrt(3) / 2, 0]])
    Q, _ = triangle_quality(V, np.array([[0, 1, 2]]))
    assert Q[0] == pytest.approx(0.0, abs=1e-12)
    Q2, Qr2 = triangle_quality(V * [3, 1, 1], np.array([[0, 1, 2]]))
    assert Q2[0] > 0 and Qr2[0] > 0


def test_uv_shape_is_checked(square_disk):
    with pytest.raises(InvalidMeshArrayError, match="expected uv of shape"):
        distortion_summary(square_disk, np.zeros((3, 2)))
    bad = square_disk.vertices[:, :2].copy()
    bad[2] = np.nan
    with pytest.raises(InvalidMeshArrayError, match="NaN"):
        angle_distortion(square_disk, bad)


def test_summary_boundary_radius(square_disk):
    mesh = TriMesh(square_disk.vertices - [0.5, 0.5, 0], square_disk.faces)
    uv = mesh.vertices[:, :2]
    from bemap.mesh import require_disk

    s = distortion_summary(mesh, uv, boundary=require_disk(mesh))
    assert s["boundary_radius_min"] == pytest.approx(0.5)
    assert s["boundary_radius_max"] == pytest.approx(np.sqrt(0.5))


def test_every_map_number_depends_on_the_map_and_the_mesh_numbers_are_labelled():
    """Two maps of one mesh: every key but the mesh's own (``mesh_*``) changes."""
    from bemap.parameterization import conformal_disk_map, equiareal_disk_map
    from bemap.shapes import bumpy_cap

    m = bumpy_cap(rings=8)
    a = distortion_summary(m, conformal_disk_map(m).uv)
    b = distortion_summary(m, equiareal_disk_map(m).uv)
    for k in a:
        if k.startswith("mesh_"):
            assert a[k] == b[k]
        elif k != "folds":
            assert a[k] != b[k], k
