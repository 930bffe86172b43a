"""Every available backend solves like a dense solve, and refactors on new values."""

from __future__ import annotations

import numpy as np
import pytest

from bemap.errors import SolverError
from bemap.solvers import SPDPattern, available_backends


def _spd(k: int, rng: np.random.Generator):
    off = np.full(k - 1, -1.0)
    A = np.diag(np.full(k, 4.0)) + np.diag(off, 1) + np.diag(off, -1)
    A[0, k - 1] = A[k - 1, 0] = -0.5
    A += np.diag(rng.uniform(0, 1, k))
    r, c = np.nonzero(np.triu(A))
    return A, r, c


@pytest.mark.parametrize("backend", available_backends())
def test_solves_and_refactors(backend):
    rng = np.random.default_rng(1)
    A, r, c = _spd(40, rng)
    pat = SPDPattern(40, r, c, backend=backend)
    B = rng.normal(size=(40, 2))
    pat.factor(A[r, c])
    assert np.allclose(pat.solve(B), np.linalg.solve(A, B))
    A2 = A + np.diag(rng.uniform(0, 3, 40))
    pat.factor(A2[r, c])
    assert np.allclose(pat.solve(B[:, 0]), np.linalg.solve(A2, B[:, 0]))
    assert pat.factorizations == 2


@pytest.mark.parametrize("backend", available_backends())
def test_rejects_non_finite(backend):
    A, r, c = _spd(5, np.random.default_rng(0))
    pat = SPDPattern(5, r, c, backend=backend)
    vals = A[r, c]
    vals[0] = np.nan
    with pytest.raises(SolverError, match="non-finite"):
        pat.factor(vals)


def test_unknown_backend():
    with pytest.raises(ValueError, match="backend must be one of"):
        SPDPattern(1, np.array([0]), np.array([0]), backend="magic")


def test_solve_before_factor():
    pat = SPDPattern(1, np.array([0]), np.array([0]), backend="scipy")
    with pytest.raises(SolverError, match="before factor"):
        pat.solve(np.ones(1))


def test_mkl_is_found_without_pypardiso_s_recursive_search(monkeypatch):
    """Inside Blender sys.prefix is /usr: pypardiso's fallback globbed /usr/lib/** for minutes
    (the add-on's hang). bemap finds MKL's runtime through the mkl wheel's own file record,
    whatever the prefix, and never imports pypardiso for it."""
    import sys

    pytest.importorskip("pypardiso", reason="PARDISO is not installed")
    from bemap.solvers import sparse

    monkeypatch.setattr(sys, "prefix", "/nonexistent")
    monkeypatch.setattr(sys, "base_prefix", "/nonexistent")
    monkeypatch.delenv("PYPARDISO_MKL_RT", raising=False)
    found = sparse._mkl_runtime_candidates()
    assert found and all("mkl_rt" in p for p in found)
    import ctypes

    assert hasattr(ctypes.CDLL(found[0]), "pardiso")


_GOMP_FIRST = """
import ctypes, ctypes.util
ctypes.CDLL(ctypes.util.find_library("gomp"))  # GNU OpenMP in the process before MKL
import numpy as np, scipy.sparse as sp
from bemap.solvers import SPDPattern
T = sp.diags([np.full(149, -1.0), np.full(150, 4.0), np.full(149, -1.0)], [-1, 0, 1])
A = sp.kronsum(T, T).tocoo()  # large enough for MKL's parallel two-column solve
up = A.row <= A.col
pat = SPDPattern(A.shape[0], A.row[up], A.col[up], backend="pardiso")
pat.factor(A.data[up])
B = np.random.default_rng(0).normal(size=(A.shape[0], 2))
print(float(np.abs(A @ pat.solve(B) - B).max()))
"""


@pytest.mark.skipif("pardiso" not in available_backends(), reason="PARDISO (mkl) not installed")
def test_pardiso_survives_gnu_openmp_loaded_first():
    """MKL picks its GNU threading layer when libgomp is already loaded (SciPy loads it
    with scikit-sparse), and that layer's parallel solve segfaults: bemap loads MKL
    sequential then, and says so."""
    import ctypes.util
    import os
    import subprocess
    import sys

    if ctypes.util.find_library("gomp") is None:
        pytest.skip("GNU OpenMP (libgomp) is not installed here")
    env = {k: v for k, v in os.environ.items() if k != "MKL_THREADING_LAYER"}
    out = subprocess.run([sys.executable, "-c", _GOMP_FIRST], capture_output=True, text=True,
                         env=env, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert float(out.stdout.split()[-1]) < 1e-10
    assert "GNU OpenMP (libgomp) was loaded before MKL" in out.stderr


def test_pypardiso_without_mkls_runtime_falls_back_to_scipy(monkeypatch):
    """pip install --target (the Blender add-on's Install button) leaves out MKL's lib/
    files: PARDISO is then not offered, and every map runs on SciPy instead of failing."""
    import ctypes.util

    from bemap.solvers import sparse

    monkeypatch.setattr(sparse, "_mkl_runtime_candidates", lambda: ["/nonexistent/libmkl_rt.so"])
    monkeypatch.setattr(ctypes.util, "find_library", lambda name: None)
    sparse._found_backends.cache_clear()
    try:
        assert "pardiso" not in sparse.available_backends()
        assert sparse.default_backend() in ("cholmod", "scipy")
    finally:
        sparse._found_backends.cache_clear()
