"""The jobs (`bemap.jobs`): what ``bemap param``, ``remesh``, ``register`` and ``batch`` run.

Each job takes a user's mesh as read; these tests hold what it returns against what it
was given: the input's own vertices, in order, the registry's option check before any
work, and the repairs' record of where every vertex came from.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from bemap.errors import MethodOptionError, NotADiskError
from bemap.jobs import (
    Repairs,
    islands_job,
    param_job,
    register_job,
    remesh_job,
    repair_mesh,
)
from bemap.mesh import TriMesh
from bemap.mesh.repair import remove_unreferenced
from bemap.shapes import bumpy_cap, planar_disk


def _holed(rings: int = 7) -> TriMesh:
    """A cap with a hole round vertex 0 (two boundary loops)."""
    disk = bumpy_cap(rings, jitter=0.1, rng=3)
    return remove_unreferenced(TriMesh(disk.vertices, disk.faces[~(disk.faces == 0).any(1)])).mesh


def _seam_split(mesh: TriMesh) -> tuple[TriMesh, np.ndarray]:
    """`mesh` with every face given its own copies of the vertices on x > 0 (an exporter's
    UV seam everywhere there); returns it and the source vertex of each copy."""
    F = mesh.faces.copy()
    right = mesh.vertices[:, 0] > 0
    extra = []
    for f in range(len(F)):   # small meshes: a loop reads better than the vectorised split
        for c in range(3):
            if right[F[f, c]]:
                extra.append(F[f, c])
                F[f, c] = mesh.n_vertices + len(extra) - 1
    source = np.r_[np.arange(mesh.n_vertices), np.array(extra, dtype=np.int64)]
    return TriMesh(mesh.vertices[source], F), source


def test_param_job_refuses_an_option_the_method_lacks_before_any_work():
    with pytest.raises(MethodOptionError, match="takes no option beta"):
        param_job(planar_disk(4), "conformal", beta=0.3)
    with pytest.raises(ValueError, match="unknown method"):
        param_job(planar_disk(4), "harmonic")
    with pytest.raises(ValueError, match="keep_filled"):
        param_job(planar_disk(4), keep_filled=True)


def test_param_job_returns_the_inputs_own_vertices_when_holes_are_filled():
    mesh = _holed()
    job = param_job(mesh, "conformal", fill_holes=True)
    assert job.mesh is not job.result.mesh and job.mesh.n_vertices == mesh.n_vertices
    assert np.array_equal(job.mesh.faces, mesh.faces)
    assert job.report["n_vertices"] == mesh.n_vertices and job.report["filled_loops"]
    assert job.result.mesh.n_vertices == mesh.n_vertices + job.report["added_vertices"]
    # the patches' own vertices are the last: the map of the input's is the first rows
    assert np.array_equal(job.uv, job.result.uv[:mesh.n_vertices])
    kept = param_job(mesh, "conformal", fill_holes=True, keep_filled=True)
    assert kept.mesh.n_vertices == job.result.mesh.n_vertices


def test_remesh_job_checks_options_and_compares_the_other_two_maps():
    mesh = bumpy_cap(6, rng=1)
    with pytest.raises(MethodOptionError):
        remesh_job(mesh, "equiareal", beta=0.5)
    one = remesh_job(mesh, "conformal", vertices=120)
    assert one.report["compare"] == {} and set(one.meshes) == {"raw", "conformal (beta 0.000)"}
    both = remesh_job(mesh, "conformal", vertices=120, compare=True)
    assert set(both.report["compare"]) == {"balanced", "equiareal"}
    assert np.array_equal(both.mesh.vertices, one.mesh.vertices)
    assert both.report["remesh"]["n_vertices"] == both.mesh.n_vertices
    assert abs(both.mesh.n_vertices - 120) <= 20
    assert len(both.meshes) == 4 and both.report["raw"]["n_vertices"] == mesh.n_vertices


def test_repair_mesh_records_the_input_vertex_of_every_vertex():
    """Weld a seam-split cap, then keep the larger part: every vertex of the result is an
    input vertex at the same place, and every face an input face."""
    cap = bumpy_cap(5, rng=2)
    split, _ = _seam_split(cap)
    small = bumpy_cap(3, rng=2)
    far = TriMesh(small.vertices + np.array([10.0, 0, 0]), small.faces)     # a second, smaller part
    both = TriMesh(np.r_[far.vertices, split.vertices],
                   np.r_[far.faces, split.faces + far.n_vertices])
    done = repair_mesh(both, Repairs(weld=True, keep_largest=True))
    assert done.mesh.n_vertices == cap.n_vertices and done.mesh.n_faces == cap.n_faces
    assert done.report["welded"]["merged_vertices"] > 0
    own = done.input_vertex
    assert (own >= 0).all() and np.array_equal(done.mesh.vertices, both.vertices[own])
    assert np.array_equal(done.input_face, far.n_faces + np.arange(cap.n_faces))


def test_repair_mesh_names_the_option_of_a_vertex_a_repair_removed():
    mesh = _holed()
    lone = TriMesh(np.r_[mesh.vertices, [[5.0, 5, 5]]], mesh.faces)
    with pytest.raises(ValueError, match=r"--puncture: vertex .* removed by the repairs"):
        repair_mesh(lone, Repairs(remove_unreferenced=True, fill_all=True,
                                  puncture=mesh.n_vertices))
    with pytest.raises(ValueError, match="--keep-largest and --component"):
        Repairs(keep_largest=True, component=0)
    with pytest.raises(NotADiskError):
        repair_mesh(planar_disk(4), Repairs(puncture=True))   # open already


def test_repair_mesh_fill_all_then_puncture_keeps_the_inputs_faces_apart():
    mesh = _holed()
    done = repair_mesh(mesh, Repairs(fill_all=True, puncture=5))
    assert done.report["filled_all"]["loops"] and done.report["punctured"]["vertex"] == 5
    patch = done.input_face < 0
    assert patch.any() and (done.input_vertex[done.mesh.faces[patch]] < 0).any()
    on_input, uv = done.on_input(np.zeros((done.mesh.n_vertices, 2)))
    assert on_input.n_faces == int((~patch).sum()) and len(uv) == on_input.n_vertices


def test_islands_job_maps_each_piece_to_its_own_disk_in_the_unit_square():
    a, b = bumpy_cap(5, rng=1), planar_disk(4)
    mesh = TriMesh(np.r_[a.vertices, b.vertices * 0.5 + [4.0, 0, 0]],
                   np.r_[a.faces, b.faces + a.n_vertices])
    job = islands_job(mesh, "conformal")
    assert job.report["n_islands"] == 2 and job.mesh.n_vertices == mesh.n_vertices
    assert job.uv.min() >= 0.0 and job.uv.max() <= 1.0
    centres = np.array([r["uv_centre"] for r in job.report["islands"]])
    radii = np.array([r["uv_radius"] for r in job.report["islands"]])
    assert np.linalg.norm(centres[0] - centres[1]) >= radii.sum()     # no overlap
    inside = np.linalg.norm(job.uv[:a.n_vertices] - centres[0], axis=1)
    assert inside.max() <= radii[0] * (1 + 1e-9)
    assert json.dumps(job.report)   # plain data


def test_register_job_keeps_the_sources_own_vertices_when_holes_are_filled(tmp_path):
    source, target = _holed(7), _holed(8)
    lm = tmp_path / "lm.json"
    lm.write_text(json.dumps({"s": {"p": [3]}, "t": {"p": [3]}}))
    job = register_job(source, target, lm, source_name="s", target_name="t", fill_holes=True)
    assert job.mesh.n_vertices == source.n_vertices
    assert np.array_equal(job.mesh.faces, source.faces)
    assert job.report["filled_loops"] and job.report["folds"] == 0
    assert "disk_residual" not in job.report
