"""The injectivity barrier (parameterization/_barrier.py): its analytic PSD-projected
Hessian against the eigen-projection of a finite-difference Hessian of its gradient."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from bemap.parameterization._barrier import barrier_terms


def _fd_projected(J: np.ndarray, theta: float, eps: float, rel: float = 1e-3) -> np.ndarray:
    """(f, 4, 4) eigen-projection (clamped at 0) of the central-difference Jacobian of the
    analytic gradient: an oracle that shares nothing with the closed form. Each face's step is
    ``rel`` times its smallest singular value (at most ``rel``): near a degenerate Jacobian the
    barrier's third derivative grows like 1/sigma_min^3, so a fixed step loses the oracle."""
    f = J.shape[0]
    h = rel * np.minimum(np.linalg.svd(J, compute_uv=False)[:, -1], 1.0)
    H = np.zeros((f, 4, 4))
    for k in range(4):
        dJ = np.zeros((f, 4))
        dJ[:, k] = h
        gp = barrier_terms(J + dJ.reshape(-1, 2, 2), theta, eps, False)[1]
        gm = barrier_terms(J - dJ.reshape(-1, 2, 2), theta, eps, False)[1]
        H[:, :, k] = (gp - gm) / (2 * h[:, None])
    H = 0.5 * (H + np.transpose(H, (0, 2, 1)))
    lam, Q = np.linalg.eigh(H)
    return (Q * np.maximum(lam, 0.0)[:, None, :]) @ np.transpose(Q, (0, 2, 1))


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), theta=st.sampled_from([0.0, 0.3, 0.9, 1.0]),
       eps=st.sampled_from([0.0, 1e-3, 0.1, 1.0]))
def test_the_closed_form_projection_is_the_eigen_projection(seed, theta, eps):
    rng = np.random.default_rng(seed)
    J = rng.normal(size=(60, 2, 2)) * rng.uniform(0.2, 3.0, size=(60, 1, 1))
    if eps == 0.0:   # eps = 0 (the Newton finishers) only where det J > 0
        flip = np.linalg.det(J) < 0
        J[flip] = J[flip][:, :, ::-1]
    J[0] = [[1.0, 0.0], [0.0, 1.0]]          # a rotation: repeated singular values
    J[1] = [[2.0, 0.0], [0.0, 2.0]]
    H = barrier_terms(J, theta, eps, True)[2]
    ref = _fd_projected(J, theta, eps)
    scale = np.abs(ref).max(axis=(1, 2)) + 1.0
    assert np.all(np.abs(H - ref).max(axis=(1, 2)) <= 1e-5 * scale[:, None].ravel())
    assert np.all(np.linalg.eigvalsh(H) >= -1e-9 * scale[:, None])   # PSD
    assert np.allclose(H, np.transpose(H, (0, 2, 1)))
