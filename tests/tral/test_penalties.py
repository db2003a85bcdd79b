"""The penalty objects (RNorm, ANorm) and the datafit: each verb against its defining property."""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest

from convexterrain.tral import LeastSquaresData, TRALDatafit
from convexterrain.tral.groups import modality_slices
from convexterrain.tral.penalties import ANorm, RNorm, block_hessian

SIZES = (2, 3, 1)
RNG = np.random.default_rng(0)


def _blocks(V):
    return [V[g, i] for g in modality_slices(SIZES) for i in range(V.shape[1])]


def test_r_norm_value_prox_and_subdifferential():
    V = RNG.standard_normal((6, 3))
    V[2:5, 1] = 0.0
    pen = RNorm(SIZES, 0.7)
    assert pen.norm(V) == pytest.approx(sum(np.linalg.norm(b) for b in _blocks(V)), rel=1e-14)
    assert pen.value(V) == pytest.approx(0.7 * pen.norm(V), rel=1e-15)
    assert RNorm(SIZES).value(V) == pen.norm(V)  # lam defaults to 1: the norm itself
    t = 0.9
    P = pen.prox(V, t)
    for b, p in zip(_blocks(V), _blocks(P)):  # block soft-thresholding at t·λ
        nb = np.linalg.norm(b)
        np.testing.assert_allclose(p, max(0.0, 1 - t * 0.7 / nb) * b if nb > 0 else 0 * b, atol=1e-15)
    # Optimality of the prox: (V − P)/t ∈ λ ∂‖P‖_R, i.e. distance 0 for the smooth part ½‖P − V‖²/t.
    assert np.max(pen.subdiff_distance(P, (P - V) / t)) < 1e-12
    assert np.max(pen.subdiff_distance(V, (V - V) / t)) > 0.1  # V itself is not the prox


def test_r_norm_dual_pieces():
    S, V = RNG.standard_normal((6, 3)), RNG.standard_normal((6, 3))
    pen = RNorm(SIZES, 0.5)
    # Dual norm: ⟨S, V⟩ ≤ ‖S‖_* ‖V‖_R, with equality at V = the largest block of S.
    assert np.sum(S * V) <= pen.dual_norm(S) * pen.norm(V) + 1e-12
    j, i = np.unravel_index(np.argmax(pen.block_norms(S)), (len(SIZES), 3))
    E = np.zeros_like(S)
    g = modality_slices(SIZES)[j]
    E[g, i] = S[g, i]
    assert np.sum(S * E) == pytest.approx(pen.dual_norm(S) * pen.norm(E), rel=1e-14)
    C = pen.project_dual_ball(S)
    assert np.all(pen.block_norms(C) <= 0.5 * (1 + 1e-15))
    inside = pen.block_norms(S) <= 0.5
    np.testing.assert_array_equal(pen.block_norms(C)[inside], pen.block_norms(S)[inside])


def test_irls_weights_majorise_the_norm_and_touch_it():
    Vt, V = RNG.standard_normal((6, 3)), RNG.standard_normal((6, 3))
    pen = RNorm(SIZES)
    w = pen.irls_weights(Vt, eps=0.0)

    def surrogate(W):  # Σ ‖v‖²/(2‖v_t‖) + ‖v_t‖/2 (docs/mathematics.md §5)
        return float(np.sum(w * W * W)) + 0.5 * pen.norm(Vt)

    assert surrogate(V) >= pen.norm(V)
    assert surrogate(Vt) == pytest.approx(pen.norm(Vt), rel=1e-14)
    U = RNG.standard_normal((3, 2))
    a = ANorm(SIZES)
    wa = a.irls_weights(Vt, U, eps=0.0)
    assert float(np.sum(wa[:, None] * (V @ U) ** 2)) + 0.5 * a.norm(Vt, U) >= a.norm(V, U)
    assert float(np.sum(wa[:, None] * (Vt @ U) ** 2)) + 0.5 * a.norm(Vt, U) == pytest.approx(a.norm(Vt, U))


def test_a_norm_value_prox_dual_and_zero_block_fit():
    V, U = RNG.standard_normal((6, 3)), RNG.standard_normal((3, 2))
    pen = ANorm(SIZES, 0.3)
    W = V @ U
    assert pen.norm(V, U) == pytest.approx(sum(np.linalg.norm(W[g]) for g in modality_slices(SIZES)), rel=1e-14)
    assert pen.value(V, U) == pytest.approx(0.3 * pen.norm(V, U), rel=1e-15)
    P = pen.prox_w(W, 2.0)
    for g in modality_slices(SIZES):
        nw = np.linalg.norm(W[g])
        np.testing.assert_allclose(P[g], max(0.0, 1 - 0.6 / nw) * W[g], atol=1e-15)
    G = RNG.standard_normal((6, 2))
    assert np.sum(G * W) <= pen.dual_norm(G) * pen.w_block_norms(W).sum() + 1e-12
    assert np.all(pen.w_block_norms(pen.project_dual_ball(G)) <= 0.3 * (1 + 1e-15))
    # Subgradients: Vᵀ Γ is the U-gradient of ‖VU‖_A at a point with every block non-zero.
    h = 1e-6
    dU = RNG.standard_normal(U.shape)
    fd = (pen.norm(V, U + h * dU) - pen.norm(V, U - h * dU)) / (2 * h)
    assert np.sum(pen.subgradient_u(V, U) * dU) == pytest.approx(fd, rel=1e-6)
    # The zero-block fit minimises ‖target + λ Γ Uᵀ‖ over the unit ball (no feasible Γ does better).
    target = RNG.standard_normal((2, 3))
    gam, best = pen.fit_zero_block(target, U)
    assert np.linalg.norm(gam) <= 1.0
    assert best == pytest.approx(np.linalg.norm(target + 0.3 * gam @ U.T), rel=1e-12)
    for _ in range(20):
        other = RNG.standard_normal(gam.shape)
        other /= max(1.0, np.linalg.norm(other))
        assert best <= np.linalg.norm(target + 0.3 * other @ U.T) + 1e-12


def test_cvxpy_expressions_equal_the_values():
    V, U = RNG.standard_normal((6, 3)), RNG.standard_normal((3, 2))
    assert RNorm(SIZES, 0.4).cvxpy(cp.Constant(V)).value == pytest.approx(RNorm(SIZES, 0.4).value(V), rel=1e-12)
    assert ANorm(SIZES, 0.4).cvxpy(cp.Constant(V @ U)).value == pytest.approx(ANorm(SIZES, 0.4).value(V, U),
                                                                              rel=1e-12)


def test_block_hessian_is_the_derivative_of_the_direction():
    x, dx, h = RNG.standard_normal(4), RNG.standard_normal(4), 1e-6
    fd = ((x + h * dx) / np.linalg.norm(x + h * dx) - (x - h * dx) / np.linalg.norm(x - h * dx)) / (2 * h)
    np.testing.assert_allclose(block_hessian(x) @ dx, fd, rtol=1e-6, atol=1e-9)


def test_datafit_gradients_and_lipschitz_constants():
    X, Y, Z = RNG.standard_normal((30, 6)), RNG.standard_normal((30, 2)), RNG.standard_normal((30, 3))
    f = TRALDatafit(LeastSquaresData.compressed(X, Y, Z))
    V, U = RNG.standard_normal((6, 3)), RNG.standard_normal((3, 2))
    assert f.value(V, U) == pytest.approx(np.sum((X @ V - Z) ** 2) + np.sum((X @ V @ U - Y) ** 2), rel=1e-11)
    dV, dU, h = RNG.standard_normal(V.shape), RNG.standard_normal(U.shape), 1e-5
    fd_v = (f.value(V + h * dV, U) - f.value(V - h * dV, U)) / (2 * h)
    assert np.sum(f.gradient_v(V, U) * dV) == pytest.approx(fd_v, rel=1e-6)
    p = f.u_step(V)  # f(V, ·) up to the constant ‖XV − Z‖²
    fd_u = (p.value(U + h * dU) - p.value(U - h * dU)) / (2 * h)
    assert np.sum(f.gradient_u(V, U) * dU) == pytest.approx(fd_u, rel=1e-6)
    # Lipschitz: ‖∇f(V1) − ∇f(V2)‖ ≤ L ‖V1 − V2‖, and tight along the top eigen-direction.
    V2 = RNG.standard_normal(V.shape)
    L = f.lipschitz_v(U)
    assert np.linalg.norm(f.gradient_v(V, U) - f.gradient_v(V2, U)) <= L * np.linalg.norm(V - V2) * (1 + 1e-12)
    Lu = f.lipschitz_u(V)
    U2 = RNG.standard_normal(U.shape)
    assert np.linalg.norm(f.gradient_u(V, U) - f.gradient_u(V, U2)) <= Lu * np.linalg.norm(U - U2) * (1 + 1e-12)
    q = np.linalg.eigh(X.T @ X)[1][:, -1]
    m = np.linalg.eigh(np.eye(3) + U @ U.T)[1][:, -1]
    E = np.outer(q, m)
    assert np.linalg.norm(f.gradient_v(V + E, U) - f.gradient_v(V, U)) == pytest.approx(L, rel=1e-10)
