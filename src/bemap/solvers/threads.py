"""Keep the BLAS thread pools from fighting MKL's over the cores.

PARDISO runs on MKL's OpenMP threads. NumPy's and SciPy's BLAS (OpenBLAS in the
PyPI wheels) keep their own pool, which spins while MKL works; on two cores a
small dense call between two factorizations (scipy's L-BFGS, a 2x2 batch
inverse) then waits for a thread that is busy. Inside the map engines
OpenBLAS is therefore held to one thread (`threadpoolctl`); MKL keeps its own.
"""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Iterator
from typing import Any

__all__ = ["blas_single_thread"]


@contextlib.contextmanager
def blas_single_thread() -> Iterator[None]:
    """Hold OpenBLAS (and BLIS) to one thread for the block; MKL is left alone.

    Nested uses are cheap (the limit is only set once per outermost block).

    Examples
    --------
    >>> with blas_single_thread():
    ...     pass
    """
    global _depth
    if _depth:
        yield
        return
    _depth += 1
    try:
        with _openblas().limit(limits=1):
            yield
    finally:
        _depth -= 1


_depth = 0


@functools.lru_cache(maxsize=1)
def _openblas() -> Any:
    """The loaded OpenBLAS / BLIS pools (looked up once: a lookup walks every library)."""
    from threadpoolctl import ThreadpoolController

    ctl = ThreadpoolController()
    return ctl.select(internal_api=["openblas", "blis"])
