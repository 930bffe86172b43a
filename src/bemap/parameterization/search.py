r"""The one-dimensional search for :math:`\beta^* = \arg\max_\beta g(\beta)`.

Two searches over :math:`\beta \in [0, 1]`, both handed a function that evaluates
g (the engine's `run`):

* ``paper=True``: bounded Brent search, MATLAB's ``fminbnd`` (SciPy's ``bounded``
  method) with TolX = 1e-4, as published;
* default: `maximise_scalar`, successive parabolic interpolation from fminbnd's
  first points that stops once the parabola's vertex is the best evaluated point; where
  g looks monotone (four points rising towards a bound) one probe half `near_bound` from
  that bound settles it, and where the search still ends near a bound, fminbnd's walk to
  the bound.

This module knows nothing of meshes.
"""

from __future__ import annotations

from collections.abc import Callable
from itertools import pairwise

import numpy as np

__all__ = ["BOUND_TOL", "CUBIC_AGREEMENT", "maximise_scalar", "search_beta"]

#: beta* within max(this, 2 xatol) of 0 or 1 is "on the bound" (fminbnd never evaluates 0 or 1)
BOUND_TOL = 1e-3

#: how far (in xatol) the cubic's maximum may lie from the best point when the parabola's
#: vertex stops the default search: on the 31 meshes of bench/accuracy.py the two agree
#: within 2.45 xatol, so their searches are unchanged, while a parabola through a wide
#: bracket of a strongly skewed function (an even power times 1 + 0.4 tanh) misses by 3
CUBIC_AGREEMENT = 2.5

_GOLD = 0.5 * (3.0 - 5.0 ** 0.5)  # 0.381966..., the golden-section fraction


def _vertex(x: tuple[float, float, float], y: tuple[float, float, float]) -> float | None:
    """Abscissa of the vertex of the parabola through three points, None unless it is a maximum."""
    (x0, x1, x2), (y0, y1, y2) = x, y
    d1, d2 = (y1 - y0) / (x1 - x0), (y2 - y1) / (x2 - x1)
    curvature = (d2 - d1) / (x2 - x0)
    if not curvature < 0.0:
        return None
    return 0.5 * (x0 + x1) - d1 / (2.0 * curvature)


def _cubic_vertex(X: list[float], Y: list[float], k: int, left: float, right: float
                  ) -> float | None:
    """The maximum in (left, right) of the cubic through the best point X[k], its two
    neighbours and the nearer next point; None with fewer than 4 points or no maximum."""
    if len(X) < 4:
        return None
    lo, hi = k - 1, k + 1
    if lo == 0 or (hi + 1 < len(X) and X[hi + 1] - X[k] < X[k] - X[lo - 1]):
        hi += 1
    else:
        lo -= 1
    x = np.asarray(X[lo:hi + 1]) - X[k]
    c = np.polynomial.polynomial.polyfit(x, np.asarray(Y[lo:hi + 1]), 3)
    # critical points: c1 + 2 c2 t + 3 c3 t^2 = 0, a maximum where 2 c2 + 6 c3 t < 0
    roots = np.roots([3.0 * c[3], 2.0 * c[2], c[1]]) if c[3] != 0.0 else (
        np.array([-c[1] / (2.0 * c[2])]) if c[2] != 0.0 else np.array([]))
    t = [float(r.real) for r in np.atleast_1d(roots) if abs(r.imag) < 1e-12
         and 2.0 * c[2] + 6.0 * c[3] * r.real < 0.0
         and left < X[k] + r.real < right]
    return X[k] + t[0] if t else None


def _golden_start(lo: float, hi: float, ev: Callable[[float], None], ys: list[float]
                  ) -> list[float]:
    """fminbnd's first points: evaluate ``lo + 0.382 (hi - lo)`` and its mirror, then
    return the golden step into the better side (the third point)."""
    a, b = lo + _GOLD * (hi - lo), hi - _GOLD * (hi - lo)
    ev(a)
    ev(b)
    return [a - _GOLD * (a - lo)] if ys[0] >= ys[1] else [b + _GOLD * (hi - b)]


def _golden_step(best: float, left: float, right: float) -> float:
    """The golden step into the larger side of the bracket around the best point."""
    return (best + _GOLD * (right - best) if right - best > best - left
            else best - _GOLD * (best - left))


#: how many evaluated points, nearest a bound, rising towards it make `fun` look monotone
#: (`maximise_scalar`'s `bound_probe`): the golden steps have then moved towards it thrice
MONOTONE_POINTS = 4


def _rises(y: list[float]) -> bool:
    """Whether `y`, the values nearest a bound first, has `MONOTONE_POINTS` values falling
    away from it (`fun` rising towards the bound)."""
    return len(y) >= MONOTONE_POINTS and all(a > b for a, b in pairwise(y))


def _probe_bound(fun: Callable[[float], float], ev: Callable[[float], None], xs: list[float],
                 ys: list[float], best: float, y_best: float, bound: float, probe: float
                 ) -> bool:
    """`maximise_scalar`'s `bound_probe` where `fun` looks monotone towards `bound`: whether
    it rises to the probe (then the probe is the last point of `xs`, `ys`).

    The probe, `probe` from the bound, must be no worse than the best point; then points
    half-way in the logarithm of the distance to the bound, again and again towards the
    probe until within 2 probes of the bound, must each be no worse than the last and no
    better than the probe (evaluated with `ev`, so they join the search where the rise
    breaks). A probe worse than the best is left out: the search goes on exactly as it
    would have without it.
    """
    sign = 1.0 if bound < best else -1.0
    yp = float(fun(bound + sign * probe))
    if yp < y_best:
        return False
    xs.append(bound + sign * probe)
    ys.append(yp)
    far, y_far = abs(best - bound), y_best
    while far > 2.0 * probe:
        far = (probe * far) ** 0.5
        ev(bound + sign * far)
        if not yp >= ys[-1] >= y_far:
            return False
        y_far = ys[-1]
    return True


def maximise_scalar(fun: Callable[[float], float], lo: float = 0.0, hi: float = 1.0, *,
                    xatol: float = 1e-2, max_evals: int = 30,
                    bound_probe: float | None = None) -> tuple[float, int]:
    """Maximise a smooth unimodal `fun` on [lo, hi] with few evaluations.

    Successive parabolic interpolation through the best point and its two neighbours,
    with golden-section steps where the parabola is not concave, points outside the
    bracket, or converges slowly (Brent's rule: a parabolic step must be shorter than half
    the step before last). It stops when the next parabolic vertex lies within `xatol` of
    the best evaluated point and the maximum of the cubic through it, its neighbours and
    the next nearest point within `CUBIC_AGREEMENT` `xatol` (a parabola through a wide
    bracket of a skewed function misplaces its vertex), when the bracket is narrower than
    2 `xatol`, or when the best point is within `xatol` of a bound; never on an
    extrapolated vertex. It starts from fminbnd's points (``lo + 0.382 (hi - lo)``, then
    the golden step into the better side).

    Parameters
    ----------
    fun : callable
        float -> float, the function to maximise (called at most `max_evals` times).
    lo, hi : float
        Bounds, never evaluated.
    xatol : float
        Absolute tolerance on the argument.
    max_evals : int
        Evaluation limit.
    bound_probe : float, optional
        Where `fun` looks monotone (the `MONOTONE_POINTS` points nearest a bound rise
        towards it), probe it this far from that bound (`_probe_bound`) and stop there if
        `fun` rises to it: golden steps would take a dozen evaluations to get there.

    Returns
    -------
    x : float
        The best *evaluated* point.
    evaluations : int

    Examples
    --------
    >>> x, n = maximise_scalar(lambda b: -(b - 0.3) ** 2, xatol=1e-3)
    >>> round(x, 3), n
    (0.3, 4)
    """
    xs: list[float] = []
    ys: list[float] = []
    steps: list[float] = []  # distance of each new point from the best point before it
    cubic_taken = probed = False

    def ev(x: float) -> None:
        xs.append(float(x))
        ys.append(float(fun(float(x))))

    ev(_golden_start(lo, hi, ev, ys)[0])
    while len(xs) < max_evals:
        X, Y = (list(a) for a in zip(*sorted(zip(xs, ys, strict=True)), strict=True))
        k = int(np.argmax(Y))
        best = X[k]
        if k in (0, len(X) - 1):  # the maximum lies between the best point and the bound
            bound = lo if k == 0 else hi
            if abs(best - bound) <= xatol:
                break
            if (bound_probe is not None and not probed and abs(best - bound) > 2 * bound_probe
                    and _rises(Y[:MONOTONE_POINTS] if k == 0 else Y[::-1][:MONOTONE_POINTS])):
                probed = True
                if _probe_bound(fun, ev, xs, ys, best, Y[k], bound, bound_probe):
                    break
                continue
            idx = [0, 1, 2] if k == 0 else [-3, -2, -1]
            v = _vertex((X[idx[0]], X[idx[1]], X[idx[2]]), (Y[idx[0]], Y[idx[1]], Y[idx[2]]))
            left, right = (bound, X[1]) if k == 0 else (X[-2], bound)
        else:
            left, right = X[k - 1], X[k + 1]
            if right - left <= 2.0 * xatol:
                break
            v = _vertex((left, best, right), (Y[k - 1], Y[k], Y[k + 1]))
            if v is not None and abs(v - best) <= xatol and len(X) >= 4:
                # the vertex is the best point: the cubic must agree (CUBIC_AGREEMENT) or
                # its maximum is tried, once; where no better, the best point stands
                c = None if cubic_taken else _cubic_vertex(X, Y, k, left, right)
                if (c is None or abs(c - best) <= CUBIC_AGREEMENT * xatol
                        or min(abs(c - x) for x in xs) < 0.5 * xatol):
                    break  # converged
                cubic_taken = True
                steps.append(abs(c - best))
                ev(c)
                if ys[-1] <= Y[k]:
                    break
                continue
            # with three points there is no cubic: the golden step below adds a fourth
        # Brent's safeguard: a parabolic step must be under half the step before last
        slow = v is not None and len(steps) >= 2 and abs(v - best) >= 0.5 * steps[-2]
        if (v is None or slow or not left + xatol < v < right - xatol
                or abs(v - best) <= xatol):
            v = _golden_step(best, left, right)
        if min(abs(v - x) for x in xs) < 0.5 * xatol:
            break
        steps.append(abs(v - best))
        ev(v)
    k = int(np.argmax(ys))
    return xs[k], len(xs)



def near_bound(xatol: float) -> float:
    """Distance from 0 or 1 within which beta* counts as "at the bound"."""
    return max(BOUND_TOL, 2.0 * xatol)


def search_beta(g: Callable[[float], float], *, paper: bool, xatol: float) -> float:
    """beta* = argmax g on (0, 1): the published fminbnd or the default parabolic search.

    Parameters
    ----------
    g : callable
        float -> float; it should cache its values (the default search may ask for
        an evaluated point again).
    paper : bool
        Use MATLAB's fminbnd, as published.
    xatol : float
        Tolerance on beta.

    Returns
    -------
    float
        An evaluated point.

    Examples
    --------
    >>> round(search_beta(lambda b: -(b - 0.3) ** 2, paper=True, xatol=1e-4), 3)
    0.3
    """
    if paper:  # MATLAB's fminbnd, as published
        return _fminbnd(g, 0.0, 1.0, xatol)[0]
    near = near_bound(xatol)
    beta, _ = maximise_scalar(g, xatol=xatol, bound_probe=0.5 * near)
    if beta in (0.5 * near, 1.0 - 0.5 * near):
        return beta   # the probe: monotone up to it, at the bound (`maximise_scalar`)
    if beta < near or beta > 1.0 - near:
        # g looks monotone: walk on towards the bound with fminbnd's tolerance, as
        # --paper does (a few more evaluations, only in this case)
        lo, hi = (0.0, 2.0 * near) if beta < 0.5 else (1.0 - 2.0 * near, 1.0)
        x, gx = _fminbnd(g, lo, hi, 1e-4)
        if gx > g(beta):
            beta = x
    return beta


def _fminbnd(g: Callable[[float], float], lo: float, hi: float, xatol: float
             ) -> tuple[float, float]:
    """The maximiser of `g` on [lo, hi] by SciPy's bounded Brent (MATLAB's fminbnd) and
    g there; SciPy's optimize is imported here only, as it loads slowly."""
    from scipy.optimize import minimize_scalar

    res = minimize_scalar(lambda b: -g(float(b)), bounds=(lo, hi), method="bounded",
                          options={"xatol": xatol})
    return float(res.x), -float(res.fun)
