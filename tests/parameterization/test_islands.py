"""Islands: every piece its own disk, packed into [0, 1]^2 without overlap at even density."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bemap.cli import main
from bemap.errors import MultipleBoundariesError
from bemap.io import read_uv, write_mesh
from bemap.jobs import islands_job
from bemap.mesh import TriMesh
from bemap.operators.geometry import signed_areas
from bemap.parameterization.packing import pack_disks
from bemap.shapes import bumpy_cap, hemisphere
from tests.mesh.test_puncture import icosphere


def pieces(*meshes: TriMesh, gap: float = 3.0) -> TriMesh:
    V, F, n = [], [], 0
    for i, m in enumerate(meshes):
        V.append(m.vertices + np.array([gap * i, 0, 0]))
        F.append(m.faces + n)
        n += m.n_vertices
    return TriMesh(np.vstack(V), np.vstack(F))


@settings(max_examples=60, deadline=None)
@given(areas=st.lists(st.floats(1e-3, 1e3), min_size=1, max_size=25),
       margin=st.sampled_from([0.0, 0.005, 0.02, 0.1]))
def test_packed_disks_never_overlap_and_keep_the_density(areas, margin):
    p = pack_disks(np.array(areas), margin=margin)
    c, r = p.centres, p.radii
    assert np.allclose(r / np.sqrt(areas), r[0] / np.sqrt(areas[0]))      # even density
    assert (c - r[:, None] >= margin / 2 - 1e-9).all()
    assert (c + r[:, None] <= 1 - margin / 2 + 1e-9).all()
    d = np.linalg.norm(c[:, None] - c[None], axis=2) - r[:, None] - r[None]
    np.fill_diagonal(d, np.inf)
    assert d.min() >= margin - 1e-9          # squares apart by the margin: disks more so
    assert 0 < p.coverage <= np.pi / 4 + 1e-9


def test_each_island_its_own_disk_at_one_texel_density():
    small, big = bumpy_cap(4), hemisphere(7)
    mesh = pieces(small, big, bumpy_cap(5, height=0.2))
    job = islands_job(mesh, "conformal", margin=0.02)
    assert job.report["n_islands"] == 3 and job.report["folds"] == 0
    uv = job.uv
    assert uv.min() >= 0 and uv.max() <= 1
    density = []
    for isl in job.report["islands"]:
        density.append(np.pi * isl["uv_radius"] ** 2 / isl["surface_area"])
    assert np.allclose(density, density[0])
    # no face of one island overlaps another island's disk: centres are apart by the radii
    c = np.array([isl["uv_centre"] for isl in job.report["islands"]])
    r = np.array([isl["uv_radius"] for isl in job.report["islands"]])
    assert np.linalg.norm(c[0] - c[1]) >= r[0] + r[1] + 0.02 - 1e-9
    assert (signed_areas(uv, mesh.faces) > 0).all()
    totals = np.average([i["angle_mean"] for i in job.report["islands"]],
                        weights=[i["surface_area"] for i in job.report["islands"]])
    assert job.report["angle_mean"] == pytest.approx(totals)


def test_an_island_that_is_not_a_disk_is_named(annulus):
    with pytest.raises(MultipleBoundariesError, match=r"^island 1 \(16 faces\): expected one"):
        islands_job(pieces(bumpy_cap(3), annulus), "conformal")


def test_closed_islands_are_punctured_each_at_its_pole():
    sphere = icosphere(2)
    job = islands_job(pieces(sphere, bumpy_cap(4)), "equiareal", puncture_closed=True)
    first = job.report["islands"][0]
    assert first["punctured"] == int(np.argmin(sphere.vertices[:, 1]))
    assert job.mesh.n_vertices == sphere.n_vertices - 1 + bumpy_cap(4).n_vertices
    assert job.report["folds"] == 0


def test_param_islands_on_the_command_line(tmp_path, capsys, annulus):
    write_mesh(tmp_path / "two.ply", pieces(bumpy_cap(4), hemisphere(5)), double=True)
    assert main(["param", str(tmp_path / "two.ply"), "-o", str(tmp_path / "two.obj"),
                 "--islands", "--margin", "0.05", "--json", "-m", "conformal"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["n_islands"] == 2 and len(rep["islands"]) == 2
    assert rep["packing"]["margin"] == 0.05
    st_ = read_uv(tmp_path / "two.obj", uv_space="disk")      # as written: texture space
    assert st_.min() >= 0 and st_.max() <= 1
    for argv, what in ((["--margin", "0.1"], "needs --islands"),
                       (["--islands", "--plot", str(tmp_path / "p.png")], "--plot"),
                       (["--islands", "--puncture", "3"], "--puncture")):
        assert main(["param", str(tmp_path / "two.ply"), "-o", str(tmp_path / "x.obj"),
                     *argv]) == 2
        assert what in capsys.readouterr().err
    assert not (tmp_path / "x.obj").exists()


def test_an_island_too_small_for_bem_gets_tuttes_embedding():
    """One triangle beside a cap: the paper's maps need three inner vertices, so the atlas
    lays the triangle out by Tutte's embedding (method 'tutte'), fold-free."""
    tri = TriMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    job = islands_job(pieces(bumpy_cap(4), tri), "conformal")
    assert [i["method"] for i in job.report["islands"]] == ["conformal", "tutte"]
    assert job.report["folds"] == 0
