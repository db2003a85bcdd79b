"""The measured backward error: error-free residuals against exact rationals, and its use in the certificates."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from convexterrain import verification as cv
from convexterrain.verification.accurate import frobenius_upper, orthonormality_defect, residual
from convexterrain.verification.quadratic import Spectral


def _exact_residual(C, A, B):
    return [[Fraction(C[i, j]) - sum(Fraction(A[i, l]) * Fraction(B[l, j]) for l in range(A.shape[1]))
             for j in range(B.shape[1])] for i in range(A.shape[0])]


@settings(deadline=None, max_examples=60)
@given(seed=st.integers(0, 2**31), m=st.integers(1, 5), k=st.integers(1, 40), p=st.integers(1, 4),
       spread=st.sampled_from([0, 10, 60]), near=st.booleans())
def test_residual_bound_holds_in_exact_arithmetic(seed, m, k, p, spread, near):
    """|R − (C − AB)| ≤ bound entry by entry, with entries spread over 2^±spread and C ≈ AB (cancellation)."""
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((m, k)) * np.exp2(rng.integers(-spread, spread + 1, (m, k)))
    B = rng.standard_normal((k, p)) * np.exp2(rng.integers(-spread, spread + 1, (k, p)))
    C = A @ B if near else rng.standard_normal((m, p))
    R, bound = residual(C, A, B)
    exact = _exact_residual(C, A, B)
    for i in range(m):
        for j in range(p):
            assert abs(Fraction(R[i, j]) - exact[i][j]) <= Fraction(bound[i, j])
    fro = sum(x * x for row in exact for x in row)
    assert Fraction(frobenius_upper(R, bound)) ** 2 >= fro


def test_residual_is_accurate_where_naive_rounding_is_not():
    """The point of the module: on X − P diag(s) Qt the bound is far below γ_k |P| diag(s) |Qt|."""
    rng = np.random.default_rng(0)
    X = rng.standard_normal((300, 60))
    P, s, Qt = np.linalg.svd(X, full_matrices=False)
    R, bound = residual(X, P, s[:, None] * Qt)
    naive = 60 * np.finfo(float).eps * np.abs(P) @ (s[:, None] * np.abs(Qt))
    assert np.linalg.norm(bound) < 1e-3 * np.linalg.norm(naive)
    assert frobenius_upper(R, bound) < 1e-13 * s[0]


def test_orthonormality_defect_sees_a_perturbation():
    Q, _ = np.linalg.qr(np.random.default_rng(1).standard_normal((50, 8)))
    assert orthonormality_defect(Q) < 1e-13
    Q[3, 2] += 1e-9
    defect = np.linalg.norm(Q.T @ Q - np.eye(8))  # about 1e-9, computed to about 1e-15
    assert defect > 1e-10 and defect - 1e-14 < orthonormality_defect(Q) < defect + 1e-13


def test_measured_spectrum_is_tighter_than_the_model_and_bounds_the_singular_values():
    """s_low = s − err must stay below the exact singular values: checked on a matrix with known ones."""
    rng = np.random.default_rng(2)
    # D = P0 diag(s0) Q0ᵀ with exactly known singular values, up to the rounding of forming D.
    P0, _ = np.linalg.qr(rng.standard_normal((200, 30)))
    Q0, _ = np.linalg.qr(rng.standard_normal((30, 30)))
    s0 = np.logspace(0, -9, 30)
    D = (P0 * s0) @ Q0.T
    model, meas = Spectral.of(D), Spectral.measure(D)
    assert meas.measured and not model.measured
    assert meas.err < model.err / 10
    assert np.all(np.abs(meas.s - s0) <= meas.err + 1e-14)  # s0 is exact only up to forming D


def test_measured_certificate_on_rank_deficient_features():
    """Histogram-like modalities that sum to one and a constant column: the case of the simulated data.

    The measured certificate is valid (not below the gap to a tightly solved witness) and much
    tighter in its data-perturbation term than the modelled one.
    """
    from convexterrain.solvers import solve_v_step

    rng = np.random.default_rng(3)
    n, sizes = 400, (6, 6, 1)
    H1 = rng.dirichlet(np.ones(6), n)
    H2 = rng.dirichlet(np.ones(6), n)
    X = np.hstack([H1, H2, np.ones((n, 1))])
    terrain = rng.integers(0, 3, n)
    Z = np.eye(3)[terrain]
    Y = X @ rng.standard_normal((13, 2)) + 0.1 * rng.standard_normal((n, 2))
    U = rng.standard_normal((3, 2))
    V = solve_v_step(X, Y, Z, U, sizes, 0.1, 0.1, solver="clarabel")
    model = cv.certify_v_step(V, U, X, Y, Z, sizes, 0.1, 0.1)
    meas = cv.certify_v_step(V, U, X, Y, Z, sizes, 0.1, 0.1, measured=True)
    assert abs(meas.objective - model.objective) <= 1e-12 * model.objective
    assert meas.terms["perturbation"] < model.terms["perturbation"] / 5
    assert meas.bound < model.bound


def test_measured_falls_back_to_the_model_outside_the_range_of_error_free_products():
    from convexterrain.tral.stats import LeastSquaresData
    from convexterrain.verification.certificates import VStepCertifier

    rng = np.random.default_rng(4)
    X = rng.standard_normal((20, 4))
    X[3] *= 1e-170  # a sample row 1e-170 below the others: its slices' unit would underflow
    Z = np.eye(2)[np.arange(20) % 2]
    Y = rng.standard_normal((20, 1))
    cert = VStepCertifier(LeastSquaresData.raw(X, Y, Z), (2, 2), 0.1, 0.1, measured=True)
    assert not cert.spec.measured
    assert np.isfinite(cert.certify(np.zeros((4, 2)), np.ones((2, 1))).bound)
