"""The core proved on real meshes anywhere: the permissively licensed meshes in tests/data.

These run even where ``../shared/meshes`` is absent (a user's clone): Table 4.1's Lion row
in paper mode, the default maps at least as accurate as the public peers on the Lion (the
accuracy targets of issue 12), and fold-free default maps.
"""

from __future__ import annotations

import warnings

import pytest

from bemap.io import read_mesh
from bemap.metrics import distortion_summary
from bemap.parameterization import balanced_disk_map, conformal_disk_map, equiareal_disk_map
from tests.conftest import BUNDLED

pytestmark = pytest.mark.slow

LION = BUNDLED / "chinese_lion.ply"


def _quiet(fn, *a, **k):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fn(*a, **k)


def test_the_bundled_lion_reproduces_its_row_of_table_4_1():
    mesh = read_mesh(LION)
    assert mesh.n_faces == 34421
    r = _quiet(balanced_disk_map, mesh, paper=True)
    s = distortion_summary(mesh, r.uv)
    assert abs(r.beta - 0.2649) <= 0.005
    assert abs(s["angle_mean"] - 4.5252) <= 0.15
    assert abs(s["area_sd"] - 0.7534) <= 0.01 * 0.7534


def test_the_lion_maps_are_at_least_as_accurate_as_the_peers_and_fold_free():
    """Choi-Lui's disk conformal map: angle mean 1.419; DiskmapSEM: area SD 0.0091
    (measured in GNU Octave, docs/accuracy.md). The published BEM maps are 1.494 and
    0.0122; the defaults must beat the peers and stay fold-free."""
    mesh = read_mesh(LION)
    c = distortion_summary(mesh, conformal_disk_map(mesh).uv)
    e = distortion_summary(mesh, equiareal_disk_map(mesh).uv)
    assert c["folds"] == 0 and e["folds"] == 0
    assert c["angle_mean"] <= 1.419
    assert e["area_sd"] <= 0.0091
    b = _quiet(balanced_disk_map, mesh)
    p = _quiet(balanced_disk_map, mesh, paper=True)
    sb, sp = distortion_summary(mesh, b.uv), distortion_summary(mesh, p.uv)
    assert sb["angle_mean"] <= 1.01 * sp["angle_mean"]
    assert sb["area_sd"] <= 1.01 * sp["area_sd"]


@pytest.mark.parametrize("name", ["spot_head.ply", "mediapipe_canonical_face.ply"])
def test_default_maps_of_the_other_bundled_meshes_are_fold_free(name):
    mesh = read_mesh(BUNDLED / name)
    for fn in (conformal_disk_map, balanced_disk_map, equiareal_disk_map):
        r = _quiet(fn, mesh)
        assert distortion_summary(mesh, r.uv)["folds"] == 0, (name, fn.__name__)
