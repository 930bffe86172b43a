"""The default beta* search (`maximise_scalar`) against analytic oracles and fminbnd."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar

from bemap.mesh import require_disk
from bemap.operators.laplacian import cotangent_weights
from bemap.parameterization import maximise_scalar
from bemap.parameterization._system import DiskSystem
from bemap.shapes import bumpy_cap
from bemap.solvers import available_backends


class _Counted:
    def __init__(self, f):
        self.f, self.calls = f, []

    def __call__(self, x):
        self.calls.append(x)
        return self.f(x)


def test_a_parabola_is_found_exactly_in_four_evaluations():
    f = _Counted(lambda b: 1.0 - (b - 0.3) ** 2)
    x, n = maximise_scalar(f, xatol=1e-3)
    # three bracketing points, then the vertex of the parabola through them, exactly
    assert n == 4 == len(f.calls)
    assert x == pytest.approx(0.3, abs=1e-12)
    assert all(0.0 < c < 1.0 for c in f.calls)


@settings(max_examples=60, deadline=None)
@given(c=st.floats(0.05, 0.95), skew=st.floats(-2.0, 2.0), p=st.sampled_from([2.0, 4.0]),
       xatol=st.sampled_from([1e-3, 2e-3, 5e-3]))
# the parabola through 0.382, 0.497 and 0.618 puts its vertex at 0.497 again: 3.1e-3 off
@example(c=0.5, skew=2.0, p=2.0, xatol=1e-3)
# the vertex of the first three points is the first point, 6.5e-3 off: three points only
@example(c=0.375447031199972, skew=-1.471060512107739, p=2.0, xatol=2e-3)
def test_smooth_unimodal_maxima_within_a_few_xatol_and_no_more_evaluations_than_fminbnd(
        c, skew, p, xatol):
    # unimodal on [0, 1]: an even power with a smooth skew that keeps the slope sign
    def f(b):
        d = b - c
        return -abs(d) ** p * (1.0 + 0.2 * skew * np.tanh(d))

    x, n = maximise_scalar(f, xatol=xatol)
    ref = minimize_scalar(lambda b: -f(b), bounds=(0, 1), method="bounded",
                          options={"xatol": xatol})
    tol = 3 * xatol if p == 2.0 else 0.05  # a quartic's maximum is flat: f, not x, decides
    assert abs(x - c) <= tol or f(x) >= f(ref.x) - 1e-12
    assert n <= ref.nfev + 2


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_monotone_functions_walk_to_the_bound(sign):
    x, n = maximise_scalar(lambda b: sign * b, xatol=2e-3)
    bound = 1.0 if sign > 0 else 0.0
    assert abs(x - bound) <= 2e-3
    assert 0.0 < x < 1.0 and n <= 15


def test_returns_an_evaluated_point():
    f = _Counted(lambda b: np.sin(3 * b) + 0.3 * b ** 3)
    x, _ = maximise_scalar(f, xatol=2e-3)
    assert x in f.calls
    assert abs(x - 0.5549) < 5e-3  # 3 cos(3b) + 0.9 b^2 = 0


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
