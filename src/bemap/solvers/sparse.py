"""Sparse symmetric positive-definite solves with a fixed pattern: analyse once, factor many.

Backends, in order of preference for ``backend="auto"``:

``"pardiso"``
    Intel MKL PARDISO through the ``pypardiso`` wheel (mtype 2, METIS ordering).
    The symbolic analysis (phase 11) runs once per pattern; each new set of values
    costs one numeric factorization (phase 22). Fastest on x86_64.
``"cholmod"``
    CHOLMOD through ``scikit-sparse`` when it is installed (needs SuiteSparse).
``"scipy"``
    SciPy's SuperLU, always available, with no symbolic reuse (slowest).
"""

from __future__ import annotations

import ctypes
import functools
import glob
import importlib.util
import os
import site
import sys
import warnings
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from bemap._typing import FloatArray, IndexArray
from bemap.errors import SolverError

__all__ = ["BACKENDS", "SPDPattern", "available_backends", "default_backend", "factor_spd"]

BACKENDS = ("pardiso", "cholmod", "scipy")


def available_backends() -> list[str]:
    """Backends whose libraries are importable here (looked up once per process)."""
    return list(_found_backends())


@functools.lru_cache(maxsize=1)
def _found_backends() -> tuple[str, ...]:
    found = []
    if importlib.util.find_spec("pypardiso") is not None and _mkl_runtime_present():
        found.append("pardiso")
    if importlib.util.find_spec("sksparse") is not None:
        found.append("cholmod")
    found.append("scipy")
    return tuple(found)


def default_backend() -> str:
    """The fastest available backend."""
    return available_backends()[0]


_PARDISO: list[Any] = []


def _mkl_runtime_candidates() -> list[str]:
    """Paths of MKL's runtime library, best first, found without searching directories.

    The ``mkl`` wheel (pypardiso's dependency) records its files: their location does not
    depend on ``sys.prefix``, which matters in a host application whose own Python runs
    with another prefix (Blender's is ``/usr``). Then ``<prefix>/lib`` of this Python (a
    conda environment's MKL), then ``PYPARDISO_MKL_RT``.
    """
    import importlib.metadata as metadata

    out = []
    env = os.environ.get("PYPARDISO_MKL_RT")
    if env:
        out.append(env)
    try:
        dist = metadata.distribution("mkl")
        files = [f for f in (dist.files or []) if "mkl_rt" in f.name]
        out += sorted((str(dist.locate_file(f)) for f in files), key=len)
    except metadata.PackageNotFoundError:
        pass
    for prefix in dict.fromkeys([sys.prefix, sys.base_prefix, site.USER_BASE or sys.prefix]):
        out += sorted(glob.glob(os.path.join(prefix, "lib", "libmkl_rt.so*")), key=len)
    return list(dict.fromkeys(out))


def _mkl_runtime_present() -> bool:
    """Whether MKL's runtime is on disk for PARDISO: a wheel installed with ``pip install
    --target`` (Blender's modules folder) has pypardiso but not MKL's ``lib/`` files, and
    then the SciPy backend is the default, not an ImportError at the first map."""
    if any(os.path.isfile(p) for p in _mkl_runtime_candidates()):
        return True
    from ctypes.util import find_library

    return (find_library("mkl_rt") or find_library("mkl_rt.1")) is not None


def _gnu_openmp_loaded() -> bool:
    """True if GNU OpenMP (libgomp, or a wheel's vendored copy) is mapped in this process."""
    try:
        with open("/proc/self/maps", encoding="utf-8", errors="replace") as fh:
            return "libgomp" in fh.read()
    except OSError:  # not Linux
        return False


def _pardiso_function() -> Any:
    """MKL's ``pardiso`` entry point, located once.

    bemap loads MKL's runtime itself (`_mkl_runtime_candidates`) and never imports
    pypardiso for it: pypardiso, when ``ctypes.util.find_library`` fails, globs
    ``sys.prefix/lib*/**`` recursively, which inside Blender (prefix ``/usr``) walks the
    whole of ``/usr/lib`` for minutes: the hang of bemap inside Blender. Its
    ``find_library`` also spawns processes, 0.6 s per start. Inside Blender MKL is
    loaded sequential (``MKL_THREADING_LAYER``): its OpenMP runtimes crash Blender.
    Where GNU OpenMP is already loaded (`_gnu_openmp_loaded`) MKL picks its GNU
    threading layer, whose parallel PARDISO solve crashes the process (MKL 2026.2 and
    Debian's libgomp; SciPy loads libgomp when scikit-sparse is installed): MKL is then
    loaded sequential too, with a warning, unless ``MKL_THREADING_LAYER`` is set (the
    INTEL layer does not help then; SEQUENTIAL and TBB run, TBB at half the speed).

    Raises
    ------
    ImportError
        No MKL runtime found (set ``PYPARDISO_MKL_RT`` to its path).
    """
    if not _PARDISO:
        if "bpy" in sys.modules:
            # inside Blender, MKL's default OpenMP runtime (Intel's, or GNU's) crashes the
            # process, which has its own threading; sequential MKL runs (tested)
            os.environ.setdefault("MKL_THREADING_LAYER", "SEQUENTIAL")
        elif "MKL_THREADING_LAYER" not in os.environ and _gnu_openmp_loaded():
            os.environ["MKL_THREADING_LAYER"] = "SEQUENTIAL"
            warnings.warn(
                "GNU OpenMP (libgomp) was loaded before MKL, and MKL's GNU threading layer "
                "crashes its PARDISO solver: PARDISO runs on one thread (factorizations 1.5-2x "
                "slower); SciPy loads libgomp when scikit-sparse is installed. Set "
                "MKL_THREADING_LAYER=SEQUENTIAL to silence this warning",
                RuntimeWarning, stacklevel=2)
        lib = None
        for path in _mkl_runtime_candidates():
            try:
                lib = ctypes.CDLL(path)
                break
            except OSError:
                continue
        if lib is None:
            from ctypes.util import find_library

            name = find_library("mkl_rt") or find_library("mkl_rt.1")   # macOS, Windows
            if name is None:
                raise ImportError("MKL's runtime (mkl_rt) was not found for PARDISO: "
                                  "pip install mkl, set PYPARDISO_MKL_RT to its path, or use "
                                  "another backend (--solver scipy)")
            lib = ctypes.CDLL(name)
        func = lib.pardiso
        func.restype = None
        _PARDISO.append(func)
    return _PARDISO[0]


class SPDPattern:
    """A symmetric sparsity pattern whose values change between factorizations.

    The pattern is given once as COO coordinates of the *upper* triangle
    (diagonal included, no duplicates). Values are passed in the same order.

    Parameters
    ----------
    size : int
        Matrix dimension k.
    rows, cols : (nnz,) int arrays
        Upper-triangle coordinates (``rows <= cols``), each at most once.
    backend : {"auto", "pardiso", "cholmod", "scipy"}, optional
    hermitian : bool, optional
        Complex Hermitian positive definite values (PARDISO's mtype 4): the upper
        triangle is given, the lower is its conjugate. A complex system of size k
        costs far less than its real 2k x 2k form. CHOLMOD falls back to SuperLU.

    Raises
    ------
    ValueError
        Unknown or unavailable backend.

    Examples
    --------
    >>> pat = SPDPattern(2, np.array([0, 0, 1]), np.array([0, 1, 1]), backend="scipy")
    >>> pat.factor(np.array([2.0, -1.0, 2.0]))
    >>> pat.solve(np.array([1.0, 1.0])).round(6).tolist()
    [1.0, 1.0]
    """

    def __init__(self, size: int, rows: IndexArray, cols: IndexArray, *,
                 backend: str = "auto", hermitian: bool = False) -> None:
        if backend == "auto":
            backend = default_backend()
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {('auto', *BACKENDS)}, got {backend!r}")
        if backend not in available_backends():
            raise ValueError(f"backend {backend!r} is not installed here; available: "
                             f"{available_backends()}")
        self.size = int(size)
        self.backend = backend
        rows = np.asarray(rows, dtype=np.int64)
        cols = np.asarray(cols, dtype=np.int64)
        # CSR of the upper triangle with sorted indices; order[k] = input slot of CSR entry k
        key = rows * self.size + cols
        self._order = np.argsort(key, kind="stable")
        r = rows[self._order]
        self._indptr = np.searchsorted(r, np.arange(self.size + 1)).astype(np.int32)
        self._indices = cols[self._order].astype(np.int32)
        self.hermitian = bool(hermitian)
        self._dtype = np.complex128 if hermitian else np.float64
        self._data = np.zeros(len(rows), dtype=self._dtype)
        # lower-to-full helpers for the scipy/cholmod backends
        self._rows, self._cols = rows, cols
        self._state: Any = None
        self.factorizations = 0
        if backend == "pardiso":
            self._pardiso_init()

    # -- PARDISO -------------------------------------------------------------
    def _pardiso_init(self) -> None:
        self._lib = _pardiso_function()
        self._pt = np.zeros(64, dtype=np.int64)
        iparm = np.zeros(64, dtype=np.int32)
        iparm[0] = 1    # non-default iparm
        iparm[1] = 3    # parallel METIS nested dissection (analysis 0.45 s vs 0.70 s at 420k)
        iparm[7] = 0    # no iterative refinement requested
        iparm[9] = 8    # pivot perturbation 1e-8
        iparm[23] = 10  # improved two-level parallel factorization (measured on 2 cores:
        #                 13-17 % faster than the classic two-level 1, 30 % than 0)
        iparm[24] = 2   # parallel forward and backward substitution (2 cores: 94 against
        #                 130 ms per two-column solve at 847k unknowns; 0 and 1 the same)
        iparm[34] = 1   # zero-based indices
        self._iparm = iparm
        self._pardiso_call(11, np.zeros((self.size, 1)))

    def _pardiso_call(self, phase: int, b: np.ndarray) -> np.ndarray:
        b = np.asfortranarray(b, dtype=self._dtype)
        x = np.zeros_like(b)
        err = ctypes.c_int32(0)
        i32 = ctypes.POINTER(ctypes.c_int32)
        f64 = ctypes.POINTER(ctypes.c_double)
        self._lib(
            self._pt.ctypes.data_as(ctypes.POINTER(ctypes.c_int64)),
            ctypes.byref(ctypes.c_int32(1)), ctypes.byref(ctypes.c_int32(1)),
            ctypes.byref(ctypes.c_int32(4 if self.hermitian else 2)),
            ctypes.byref(ctypes.c_int32(phase)),
            ctypes.byref(ctypes.c_int32(self.size)),
            self._data.ctypes.data_as(f64), self._indptr.ctypes.data_as(i32),
            self._indices.ctypes.data_as(i32), None,
            ctypes.byref(ctypes.c_int32(b.shape[1])), self._iparm.ctypes.data_as(i32),
            ctypes.byref(ctypes.c_int32(0)), b.ctypes.data_as(f64), x.ctypes.data_as(f64),
            ctypes.byref(err))
        if err.value != 0:
            raise SolverError(
                f"PARDISO phase {phase} failed with error {err.value} (matrix not positive "
                "definite or out of memory)")
        return x

    def __del__(self) -> None:
        if getattr(self, "backend", None) == "pardiso" and hasattr(self, "_pt"):
            try:
                self._pardiso_call(-1, np.zeros((self.size, 1)))
            except Exception:  # pragma: no cover - interpreter shutdown
                pass

    # -- common --------------------------------------------------------------
    def factor(self, values: FloatArray) -> None:
        """Numerically factor the matrix with upper-triangle `values` (input order).

        Raises
        ------
        SolverError
            If the matrix is not positive definite or has non-finite values.
        """
        values = np.asarray(values, dtype=self._dtype)
        if not np.isfinite(values).all():
            raise SolverError("matrix to factor has non-finite entries")
        self._data[:] = values[self._order]
        self.factorizations += 1
        if self.backend == "pardiso":
            self._pardiso_call(22, np.zeros((self.size, 1)))
            self._state = True
            return
        A = self._full_csc(values)
        if self.backend == "cholmod" and not self.hermitian:
            from sksparse.cholmod import CholmodNotPositiveDefiniteError, cholesky

            try:
                if self._state is None:
                    self._state = cholesky(A)
                else:
                    self._state.cholesky_inplace(A)
            except CholmodNotPositiveDefiniteError as exc:
                raise SolverError(f"CHOLMOD: matrix is not positive definite: {exc}") from exc
            return
        try:
            self._state = spla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                    options={"SymmetricMode": True})
        except RuntimeError as exc:
            raise SolverError(f"SuperLU: matrix is singular: {exc}") from exc

    def _full_csc(self, values: FloatArray) -> sp.csc_array:
        off = self._rows != self._cols
        r = np.concatenate([self._rows, self._cols[off]])
        c = np.concatenate([self._cols, self._rows[off]])
        v = np.concatenate([values, np.conj(values[off])])
        return sp.csc_array(sp.coo_array((v, (r, c)), shape=(self.size, self.size)))

    def solve(self, b: FloatArray) -> FloatArray:
        """Solve with the last factorization; `b` is (k,) or (k, r).

        Raises
        ------
        SolverError
            If nothing was factored or the solution is not finite.
        """
        if self._state is None:
            raise SolverError("solve called before factor")
        b = np.asarray(b, dtype=self._dtype)
        B = b.reshape(self.size, -1)
        if self.backend == "pardiso":
            X = self._pardiso_call(33, B)
        elif self.backend == "cholmod" and not self.hermitian:
            X = self._state(B)
        else:
            X = self._state.solve(B)
        X = np.ascontiguousarray(X).reshape(b.shape)
        if not np.isfinite(X).all():
            raise SolverError(f"{self.backend} solve produced non-finite values")
        return X


def factor_spd(A: sp.sparray | sp.spmatrix, *, backend: str = "auto") -> SPDPattern:
    """Factor a symmetric positive definite sparse matrix once; solve with ``.solve(b)``.

    Only the upper triangle of `A` is read.

    Raises
    ------
    SolverError
        If `A` is not positive definite (or has non-finite entries).

    Examples
    --------
    >>> A = sp.csr_array(np.array([[2.0, -1.0], [-1.0, 2.0]]))
    >>> factor_spd(A, backend="scipy").solve(np.array([1.0, 1.0])).round(6).tolist()
    [1.0, 1.0]
    """
    C = sp.coo_array(A)
    C.sum_duplicates()
    up = C.row <= C.col
    pattern = SPDPattern(C.shape[0], C.row[up].astype(np.int64), C.col[up].astype(np.int64),
                         backend=backend)
    pattern.factor(C.data[up])
    return pattern
