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

__all__ = ["COMMON_OPTIONS", "METHODS", "BEMReport", "DiskMap", "GEvaluation",
           "check_method_options", "method_options", "parameterize_disk", "register_method"]


@dataclass(frozen=True)
class GEvaluation:
    """One evaluation of g(beta) = min E_beta during the beta* search."""

    beta: float
    energy: float
    iterations: int
    energies: tuple[float, ...]
    #: why it stopped: "increase" (a step raised the energy: the published rule),
    #: "converged", "max_iter", "stationary" (the initial map, which neither the
    #: iteration, full or damped, nor a gradient step lowers) or "solver"
    stop: str = ""
    #: accepted first steps that were damped because the full step raised the energy
    damped: int = 0
    #: accepted preconditioned gradient steps (off an initial map the iteration cannot
    #: improve)
    descent: int = 0


@dataclass(frozen=True)
class BEMReport:
    """What the balanced energy minimization (Algorithm 1) reports about its run.

    Only the BEM methods (balanced, conformal, equiareal) have one; a disk map made
    another way (a Tutte or harmonic map, say) leaves ``DiskMap.bem`` as None.

    Attributes
    ----------
    beta : float
        The balancing coefficient used (beta* when searched).
    energy : float
        E_beta of the map (2.3).
    iterations : int
        Iterations (2.7)-(2.10) accepted for the returned map.
    energies : tuple of float
        E_beta per iteration, the initial map first (Fig. 4.1).
    evaluations : tuple of GEvaluation
        Every g(beta) evaluated, in order (empty for a fixed beta).
    """

    beta: float
    energy: float
    iterations: int
    energies: tuple[float, ...] = ()
    evaluations: tuple[GEvaluation, ...] = ()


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
        The registered method that made it (``"conformal"``, ``"equiareal"``,
        ``"balanced"``, ...).
    seconds : dict
        Wall times; ``"total"`` always, the BEM methods add ``"initial"``,
        ``"search"`` and ``"fold_repair"``.
    info : dict
        Mode, backend, factorization count, fold repair and degeneracy notes.
    bem : BEMReport or None
        The BEM run (beta, E_beta, iterations, energies, g(beta) evaluations);
        None for a method that is not an energy minimization. `beta`, `energy`,
        `iterations`, `energies` and `evaluations` read it (None, None, 0, (), ()
        without one).
    """

    mesh: TriMesh
    uv: FloatArray
    boundary: IndexArray
    method: str
    seconds: dict[str, float] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)
    bem: BEMReport | None = None

    def __post_init__(self) -> None:
        uv = np.array(self.uv, dtype=np.float64)
        uv.setflags(write=False)
        object.__setattr__(self, "uv", uv)

    @property
    def beta(self) -> float | None:
        """The balancing coefficient (None for a method that has none)."""
        return None if self.bem is None else self.bem.beta

    @property
    def energy(self) -> float | None:
        """E_beta of the map (None for a method that minimizes no E_beta)."""
        return None if self.bem is None else self.bem.energy

    @property
    def iterations(self) -> int:
        """Iterations (2.7)-(2.10) accepted (0 for a non-iterative method)."""
        return 0 if self.bem is None else self.bem.iterations

    @property
    def energies(self) -> tuple[float, ...]:
        """E_beta per iteration, the initial map first."""
        return () if self.bem is None else self.bem.energies

    @property
    def evaluations(self) -> tuple[GEvaluation, ...]:
        """Every g(beta) evaluated in a beta* search."""
        return () if self.bem is None else self.bem.evaluations


DiskMethod = Callable[..., DiskMap]
METHODS: dict[str, DiskMethod] = {}


#: the keyword options every registered method takes
COMMON_OPTIONS = ("backend", "paper")


def register_method(name: str) -> Callable[[DiskMethod], DiskMethod]:
    """Register a disk-map function under `name` (used by `parameterize_disk` and the CLI).

    Every method has one signature, ``(mesh, /, *, backend="auto", paper=False,
    **its own options)``: the mesh positional-only, everything else keyword-only,
    `backend` and `paper` always (a method with no published variant treats `paper`
    as its only mode). The registry checks this when the method is registered.

    Raises
    ------
    ValueError
        If `name` is taken.
    TypeError
        If the function does not have that signature.
    """

    def decorator(func: DiskMethod) -> DiskMethod:
        if name in METHODS:
            raise ValueError(f"parameterization method {name!r} already registered")
        params = list(inspect.signature(func).parameters.values())
        P = inspect.Parameter
        if not params or params[0].kind is not P.POSITIONAL_ONLY or any(
                p.kind not in (P.KEYWORD_ONLY, P.VAR_KEYWORD) for p in params[1:]):
            raise TypeError(f"method {name!r}: expected the signature (mesh, /, *, backend=..., "
                            "paper=..., **options): the mesh positional-only, the rest "
                            "keyword-only")
        missing = [o for o in COMMON_OPTIONS if o not in {p.name for p in params}]
        if missing:
            raise TypeError(f"method {name!r} takes no {', '.join(missing)}; every method "
                            f"takes {', '.join(COMMON_OPTIONS)}")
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
