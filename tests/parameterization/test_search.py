"""The default beta* search (`maximise_scalar`) against analytic oracles and fminbnd."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar

from bemap.parameterization.kernels import maximise_scalar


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


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_monotone_function_is_settled_by_one_probe_at_the_bound(sign):
    """The issue's cowboy hat (23 evaluations, beta* at 0): four points rising towards a
    bound, then one probe `bound_probe` from it that is no worse: the search stops there."""
    f = _Counted(lambda b: sign * b)
    x, n = maximise_scalar(f, xatol=1e-4, bound_probe=5e-4)
    assert x == pytest.approx(1.0 - 5e-4 if sign > 0 else 5e-4, abs=1e-15)
    # the golden start and its next step, the probe, checks at 17, 4.1, 2.0 and 1.4 probes
    assert n == 9 == len(f.calls)
    _, walked = maximise_scalar(lambda b: sign * b, xatol=1e-4)
    assert walked > 12


@settings(max_examples=40, deadline=None)
@given(c=st.floats(0.002, 0.3), skew=st.floats(-2.0, 2.0))
def test_a_probe_that_is_worse_leaves_the_search_as_it_was(c, skew):
    """A maximum near the bound looks monotone to the first points. Where the probe beyond
    it is worse, it is left out: the same points are evaluated (but for the probe) and the
    same point is returned as without a probe. Where the probe is better but the maximum
    lies between it and the best point, the check half-way finds that and the search goes
    on: as good a point as without the probe."""
    def g(b):
        d = b - c
        return -d * d * (1.0 + 0.2 * skew * np.tanh(d))

    plain, probed = _Counted(g), _Counted(g)
    x0, _ = maximise_scalar(plain, xatol=1e-4)
    x1, _ = maximise_scalar(probed, xatol=1e-4, bound_probe=5e-4)
    if g(5e-4) < max(g(x) for x in probed.calls[:4]):      # a worse probe: left out
        assert [x for x in probed.calls if x != 5e-4] == plain.calls and x1 == x0
    else:
        assert g(x1) >= g(x0) - 1e-9 or abs(x1 - c) <= 2e-3, (x0, x1)
