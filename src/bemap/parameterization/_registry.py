"""The disk-map result type and the method registry."""

from __future__ import annotations

import inspect
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.errors import MethodOptionError
from bemap.mesh.core import TriMesh

__all__ = ["METHODS", "DiskMap", "GEvaluation", "check_method_options", "method_options",
           "parameterize_disk", "register_method"]


@dataclass(frozen=True)
class GEvaluation:
    """One evaluation of g(beta) = min E_beta during the beta* search."""

    beta: float
    energy: float
    iterations: int
    energies: tuple[float, ...]


@dataclass(frozen=True)
class DiskMap:
    """Result of a disk parameterization. Plain data, no behaviour.

    Attributes
    ----------
    mesh : TriMesh
        The input mesh (unchanged).
    uv : (n, 2) float array
        The map; boundary vertices lie on the unit circle.
    boundary : (b,) int array
        The boundary loop, in face orientation.
    method : str
        ``"conformal"``, ``"equiareal"`` or ``"balanced"``.
    beta : float
        The balancing coefficient used (beta* when searched).
    energy : float
        E_beta of `uv` (2.3).
    iterations : int
        Iterations (2.7)-(2.10) accepted for the returned map.
    energies : tuple of float
        E_beta per iteration, the initial map first (Fig. 4.1).
    evaluations : tuple of GEvaluation
        Every g(beta) evaluated, in order (empty for a fixed beta).
    seconds : dict
        Wall times: ``"initial"``, ``"search"``, ``"fold_repair"``, ``"total"``.
    info : dict
        Mode, backend, factorization count, fold repair and degeneracy notes.
    """

    mesh: TriMesh
    uv: FloatArray
    boundary: IndexArray
    method: str
    beta: float
    energy: float
    iterations: int
    energies: tuple[float, ...] = ()
    evaluations: tuple[GEvaluation, ...] = ()
    seconds: dict[str, float] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        uv = np.array(self.uv, dtype=np.float64)
        uv.setflags(write=False)
        object.__setattr__(self, "uv", uv)


DiskMethod = Callable[..., DiskMap]
METHODS: dict[str, DiskMethod] = {}


def register_method(name: str) -> Callable[[DiskMethod], DiskMethod]:
    """Register a disk-map function under `name` (used by `parameterize_disk` and the CLI)."""

    def decorator(func: DiskMethod) -> DiskMethod:
        if name in METHODS:
            raise ValueError(f"parameterization method {name!r} already registered")
        METHODS[name] = func
        return func

    return decorator


def method_options(method: str) -> tuple[str, ...]:
    """The keyword options a registered method takes, in its signature's order.

    Raises
    ------
    ValueError
        If `method` is unknown (the message lists the valid ones).

    Examples
    --------
    >>> "beta" in method_options("balanced"), "beta" in method_options("conformal")
    (True, False)
    """
    try:
        func = METHODS[method]
    except KeyError:
        raise ValueError(f"unknown method {method!r}; choose one of {sorted(METHODS)}") from None
    params = inspect.signature(func).parameters.values()
    return tuple(p.name for p in params if p.kind is inspect.Parameter.KEYWORD_ONLY)


def check_method_options(method: str, options: dict[str, Any]) -> None:
    """Refuse options that `method` does not take, naming the ones it does.

    Raises
    ------
    MethodOptionError
        For an option the method does not take (``bemap param -m conformal --beta 0.3``
        would otherwise be silently beta = 0).
    """
    takes = method_options(method)
    bad = sorted(set(options) - set(takes))
    if bad:
        raise MethodOptionError(f"the {method} method takes no option {', '.join(bad)}; it "
                                f"takes: {', '.join(takes)}")


def parameterize_disk(mesh: TriMesh, method: str = "balanced", **options: Any) -> DiskMap:
    """Dispatch to a registered method by name.

    Raises
    ------
    ValueError
        If `method` is unknown (the message lists the valid ones).
    MethodOptionError
        If `options` holds one that the method does not take.
    """
    check_method_options(method, options)
    return METHODS[method](mesh, **options)
