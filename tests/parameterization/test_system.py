"""DiskSystem: the factor-once systems every map solves on (parameterization/_system.py)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from hypothesis import given, settings
from hypothesis import strategies as st

from bemap.mesh import require_disk
from bemap.operators.laplacian import cotangent_weights
from bemap.parameterization._system import DiskSystem
from bemap.shapes import bumpy_cap
from bemap.solvers import available_backends


@pytest.mark.parametrize("backend", available_backends())
def test_pinned_solve_shares_the_interior_pattern_and_matches_a_direct_solve(backend):
    mesh = bumpy_cap(8)
    system = DiskSystem(mesh, require_disk(mesh), backend=backend)
    n = mesh.n_vertices
    rng = np.random.default_rng(0)
    rhs = rng.normal(size=(n, 2))
    rhs -= rhs.mean(axis=0)  # consistent: L 1 = 0
    w = cotangent_weights(mesh)
    z = system.solve_pinned(w, rhs, pinned=5)
    E = mesh.edges
    L = sp.coo_array((np.concatenate([-w, -w]), (np.concatenate([E[:, 0], E[:, 1]]),
                                                  np.concatenate([E[:, 1], E[:, 0]]))),
                     shape=(n, n)).tocsr()
    L = L - sp.diags_array(np.asarray(L.sum(axis=1)).ravel())
    keep = np.arange(n) != 5
    ref = spla.spsolve(L[keep][:, keep].tocsc(), rhs[keep, 0] + 1j * rhs[keep, 1])
    assert z[5] == 0
    assert np.allclose(z[keep], ref)
    # the full singular system holds too (sum(rhs) = 0)
    assert np.allclose(L @ z, rhs[:, 0] + 1j * rhs[:, 1])
    # the interior block is then refactored, not taken from the pinned factorization
    out = system.solve_interior(w, z)
    assert np.allclose((L @ out)[system.I], 0.0, atol=1e-10)
    assert np.array_equal(out[system.B], z[system.B])  # carried through the identity rows
    assert system.interior.pattern.factorizations == 2


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), rings=st.integers(2, 7))
def test_stretch_weights_by_the_law_of_cosines_equal_the_corner_dot_products(seed, rings):
    """The fixed sparse matrix times squared image lengths is the literal (2.2) weights,
    for any map, folded or not, and the degree by incidence matrix is the row sum."""
    from bemap.operators.laplacian import stretch_weights

    mesh = bumpy_cap(rings)
    system = DiskSystem(mesh, require_disk(mesh))
    rng = np.random.default_rng(seed)
    uv = rng.normal(size=(mesh.n_vertices, 2))  # random: many folded image triangles
    z = uv[:, 0] + 1j * uv[:, 1]
    ref = stretch_weights(mesh, uv)
    assert np.allclose(system.stretch_weights(z), ref, rtol=1e-10,
                       atol=1e-12 * np.abs(ref).max())
    w = rng.uniform(0.1, 2.0, len(mesh.edges))
    E = mesh.edges
    degree = np.bincount(E[:, 0], w, mesh.n_vertices) + np.bincount(E[:, 1], w, mesh.n_vertices)
    assert np.allclose(system.degree(w), degree)
