"""``ball_constrained_lstsq``: min ‖A + λ Γ Uᵀ‖_F over ‖Γ‖_F ≤ 1, exact and overflow-free."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from convexterrain.tral.penalties import ball_constrained_lstsq, safe_norm


def _kkt_check(A, U, lam, G, val):
    """Feasible, value consistent, and no feasible direction improves (projected-gradient test).

    The check runs on the equivalent problem (A/‖A‖, λ/‖A‖), which has the same Γ, so that the
    test's own arithmetic does not overflow where the function under test must not.
    """
    assert np.linalg.norm(G) <= 1.0
    sA = float(safe_norm(A))
    A, lam, val = A / sA, lam / sA, val / sA
    R = A + lam * G @ U.T
    assert val == pytest.approx(float(safe_norm(R)), rel=1e-9, abs=1e-12 * float(safe_norm(A)))
    grad = lam * R @ U  # ½ ∇_Γ ‖A + λΓUᵀ‖²
    # Optimality of a convex problem on the ball: grad = −μ Γ with μ ≥ 0, or grad ≈ 0 inside.
    if safe_norm(G) < 1.0 - 1e-9:
        assert safe_norm(grad) <= 1e-8 * max(lam * safe_norm(A) * safe_norm(U), 1e-300)
    else:
        # Normalise each factor first: an additive guard such as "+ 1e-300" in the denominator
        # is not negligible when the gradient itself is ~1e-293 (A ~ 1e-143, lam ~ 1e-150).
        ng, nG = safe_norm(grad), safe_norm(G)
        cos = -float(np.sum((grad / ng) * (G / nG))) if ng > 0 and nG > 0 else 1.0
        assert cos >= 1 - 1e-8 or safe_norm(grad) <= 1e-8 * lam * safe_norm(A) * safe_norm(U)


@settings(deadline=None, max_examples=60)
@given(seed=st.integers(0, 2**31), dj=st.integers(1, 4), c=st.integers(1, 4), r=st.integers(1, 3),
       ea=st.integers(-150, 150), el=st.integers(-150, 150))
def test_optimal_and_feasible_at_every_scale(seed, dj, c, r, ea, el):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((dj, c)) * 10.0**ea
    U = rng.standard_normal((c, r))
    lam = 10.0**el
    G, val = ball_constrained_lstsq(A, U, lam)
    assert np.all(np.isfinite(G)) and np.isfinite(val)
    _kkt_check(A, U, lam, G, val)


def test_issue_overflow_case_and_scale_covariance():
    G, val = ball_constrained_lstsq(np.array([[3e100, 4e100]]), np.eye(2), 1e100)
    np.testing.assert_allclose(G, [[-0.6, -0.8]], rtol=1e-12)
    assert val == pytest.approx(4e100, rel=1e-12)
    rng = np.random.default_rng(0)
    A, U = rng.standard_normal((3, 4)), rng.standard_normal((4, 2))
    G1, v1 = ball_constrained_lstsq(A, U, 0.7)
    G2, v2 = ball_constrained_lstsq(1e200 * A, U, 0.7e200)  # the same problem, scaled
    np.testing.assert_allclose(G1, G2, rtol=1e-9, atol=1e-12)
    assert v2 / 1e200 == pytest.approx(v1, rel=1e-9)
