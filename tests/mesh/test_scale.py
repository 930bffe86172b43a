"""Meshes of any size: bemap's answers do not depend on the unit a surface is in.

A power of two changes a float's exponent only, so a mesh scaled by ``2**k`` must give
bit for bit the same maps and scale-free measures (the oracle); a mesh in units of 1e100
or 1e-100, whose squared lengths over- or underflow, must give the unit mesh's answers to
rounding, where it used to be refused as "zero area".
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bemap import TriMesh, parameterize_disk
from bemap.applications.remesh import remesh_quality
from bemap.cli import main
from bemap.io import read_mesh, read_uv, write_mesh
from bemap.mesh.checks import find_degenerate_faces
from bemap.mesh.core import SAFE_EXPONENT, unit_scaled
from bemap.metrics.distortion import distortion_summary
from bemap.shapes import bumpy_cap

CAP = bumpy_cap(7, jitter=0.1, rng=2)
METHODS = ("balanced", "conformal", "equiareal")


def _scaled(mesh: TriMesh, s: float) -> TriMesh:
    return TriMesh(mesh.vertices * s, mesh.faces)


@settings(max_examples=25, deadline=None)
@given(st.integers(-1000, 1000))
def test_double_areas_scale_exactly_by_powers_of_two(k):
    big = _scaled(CAP, 2.0**k)
    with np.errstate(over="ignore", under="ignore"):
        expected = np.ldexp(CAP.double_areas, 2 * k)   # exact while representable
    ok = np.isfinite(expected) & (expected >= np.finfo(float).tiny)
    assert np.array_equal(big.double_areas[ok], expected[ok])
    assert find_degenerate_faces(big).size == 0   # scale-free, even where areas overflow


@pytest.mark.parametrize("k", [-300, -SAFE_EXPONENT - 5, 200, 900])
def test_maps_are_bit_for_bit_those_of_the_unit_mesh_under_powers_of_two(k):
    big = _scaled(CAP, 2.0**k)
    assert unit_scaled(big) is not big   # the extreme path is the one under test
    for method in METHODS:
        a, b = parameterize_disk(CAP, method), parameterize_disk(big, method)
        assert np.array_equal(a.uv, b.uv), method
        assert a.energy == b.energy and b.mesh is big
        sa, sb = distortion_summary(CAP, a.uv), distortion_summary(big, b.uv)
        for key in ("angle_mean", "angle_sd", "area_mean", "area_sd", "folds",
                    "mesh_quality_rel_mean"):
            assert sa[key] == sb[key], key
        assert sb["mesh_quality_mean"] == np.ldexp(sa["mesh_quality_mean"], k)


@pytest.mark.parametrize("s", [1e100, 1e-100, 1e300, 1e-300])
def test_a_mesh_in_extreme_units_maps_like_the_unit_mesh(s):
    big = _scaled(CAP, s)
    ref = remesh_quality(CAP)
    q = remesh_quality(big)
    assert q["angle_sd"] == pytest.approx(ref["angle_sd"], rel=1e-9)
    assert q["area_cv"] == pytest.approx(ref["area_cv"], rel=1e-9)
    for method in METHODS:
        a, b = parameterize_disk(CAP, method), parameterize_disk(big, method)
        assert np.abs(a.uv - b.uv).max() < 1e-6, method
        assert distortion_summary(big, b.uv)["folds"] == 0


def test_the_cli_maps_a_mesh_in_units_of_1e100_and_refuses_to_lose_it_in_float32(
        tmp_path, capsys):
    write_mesh(tmp_path / "big.obj", _scaled(CAP, 1e100))   # OBJ keeps 17 digits
    assert main(["param", str(tmp_path / "big.obj"), "-o", str(tmp_path / "m.obj"), "-q"]) == 0
    uv = read_uv(tmp_path / "m.obj")
    assert np.abs(uv - parameterize_disk(CAP).uv).max() < 1e-6
    assert main(["metrics", str(tmp_path / "big.obj"), "--uv", str(tmp_path / "m.obj"),
                 "--json"]) == 0
    assert '"folds": 0' in capsys.readouterr().out
    for s in (1e100, 1e-100):
        out = tmp_path / f"m{s:g}.ply"
        write_mesh(tmp_path / "in.obj", _scaled(CAP, s))
        assert main(["param", str(tmp_path / "in.obj"), "-o", str(out)]) == 1
        err = capsys.readouterr().err
        assert "float32" in err and "--double" in err and len(err.strip().splitlines()) == 1
        assert not out.exists()
        assert main(["param", str(tmp_path / "in.obj"), "-o", str(out), "--double", "-q"]) == 0
        assert np.array_equal(read_mesh(out).vertices, _scaled(CAP, s).vertices)
