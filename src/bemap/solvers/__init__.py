"""Sparse linear solvers (factor once, solve many)."""

from bemap.solvers.sparse import (
    BACKENDS,
    SPDPattern,
    available_backends,
    default_backend,
    factor_spd,
)

__all__ = ["BACKENDS", "SPDPattern", "available_backends", "default_backend", "factor_spd"]
