"""Analytic identities of the Laplacians (2.1)-(2.3)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings

from bemap.mesh import TriMesh
from bemap.operators import (
    assemble_laplacian,
    cotangent_laplacian,
    cotangent_weights,
    dirichlet_energy,
    face_areas,
    laplacian_frobenius_norm,
    signed_areas,
    stretch_weights,
)
from tests.strategies import disk_meshes


@settings(max_examples=25, deadline=None)
@given(mesh=disk_meshes())
def test_dirichlet_energy_of_planar_identity_is_area(mesh):
    flat = TriMesh(np.column_stack([mesh.vertices[:, :2], np.zeros(mesh.n_vertices)]),
                   mesh.faces)
    uv = flat.vertices[:, :2]
    area = face_areas(uv, mesh.faces).sum()
    assert np.isclose(dirichlet_energy(flat, cotangent_weights(flat), uv), area, rtol=1e-10)


@settings(max_examples=25, deadline=None)
@given(mesh=disk_meshes())
def test_laplacian_is_symmetric_psd_with_zero_row_sums(mesh):
    L = cotangent_laplacian(mesh).toarray()
    assert np.allclose(L, L.T)
    assert np.allclose(L.sum(axis=1), 0.0, atol=1e-10)
    assert np.linalg.eigvalsh(L).min() > -1e-9


@settings(max_examples=25, deadline=None)
@given(mesh=disk_meshes())
def test_stretch_energy_identity(mesh):
    """1/2 f^T L_S(f) f = sum |f(tau)|^2 / |tau| for any map, folded ones included."""
    rng = np.random.default_rng(0)
    uv = rng.normal(size=(mesh.n_vertices, 2))
    w = stretch_weights(mesh, uv)
    expected = (signed_areas(uv, mesh.faces) ** 2 / face_areas(mesh.vertices, mesh.faces)).sum()
    assert np.isclose(dirichlet_energy(mesh, w, uv), expected, rtol=1e-9)


def test_stretch_equals_cotangent_for_the_identity(square_disk):
    """On a planar mesh mapped by the identity, L_S(f) = L_D."""
    uv = square_disk.vertices[:, :2]
    assert np.allclose(stretch_weights(square_disk, uv), cotangent_weights(square_disk))


def test_frobenius_norm_matches_dense(square_disk):
    w = cotangent_weights(square_disk)
    dense = assemble_laplacian(square_disk, w).toarray()
    assert np.isclose(laplacian_frobenius_norm(square_disk, w), np.linalg.norm(dense))


def test_right_triangle_cotangents():
    m = TriMesh([[0, 0, 0], [2, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    w = dict(zip(map(tuple, m.edges.tolist()), cotangent_weights(m), strict=True))
    # edge (0,1) is opposite the angle at vertex 2: cot = 1/2 (adjacent 1 over opposite 2)
    assert np.isclose(w[(0, 1)], 0.5 * 0.5)
    assert np.isclose(w[(0, 2)], 0.5 * 2.0)
    assert np.isclose(w[(1, 2)], 0.0)
