import numpy as np
import pytest

import convexterrain as ct
from convexterrain.tral import ANorm, LeastSquaresData, RNorm, TRALProblem, objective_terms


def test_objective_matches_hand_computation():
    # d = 3 with modalities (2, 1), c = 2, r = 1, n = 2, computed by hand below.
    X = np.array([[1.0, 0.0, 2.0], [0.0, 1.0, -1.0]])
    Z = np.array([[1.0, 0.0], [0.0, 1.0]])
    Y = np.array([[0.5], [1.0]])
    V = np.array([[1.0, 0.0], [0.0, 2.0], [3.0, 4.0]])
    U = np.array([[1.0], [-1.0]])
    # XV = [[7, 8], [-3, -2]];  XV − Z = [[6, 8], [-3, -3]] → 36 + 64 + 9 + 9 = 118
    # XVU = [[-1], [-1]];  XVU − Y = [[-1.5], [-2]] → 2.25 + 4 = 6.25
    # R: column 0: ‖(1,0)‖ + |3| = 4; column 1: ‖(0,2)‖ + |4| = 6 → 10
    # VU = [[1], [-2], [-1]]: ‖(1,−2)‖ + |−1| = √5 + 1
    expected = 118 + 6.25 + 0.5 * 10 + 2.0 * (np.sqrt(5) + 1)
    assert ct.tral_objective(V, U, X, Y, Z, (2, 1), 0.5, 2.0) == pytest.approx(expected, rel=1e-14)
    t = ct.tral_objective_terms(V, U, X, Y, Z, (2, 1), 0.5, 2.0)
    assert (t.representation_loss, t.behavior_loss, t.r_norm) == pytest.approx((118, 6.25, 10))
    assert t.a_norm == pytest.approx(np.sqrt(5) + 1)


def test_compressed_form_equals_raw(small, rng):
    X, Y, Z, sizes = small
    raw, comp = LeastSquaresData.raw(X, Y, Z), LeastSquaresData.compressed(X, Y, Z)
    assert comp.A.shape == (X.shape[1], X.shape[1])
    for _ in range(5):
        V = rng.standard_normal((X.shape[1], Z.shape[1]))
        U = rng.standard_normal((Z.shape[1], Y.shape[1]))
        a = objective_terms(V, U, raw, sizes, 0.3, 0.7).total
        b = objective_terms(V, U, comp, sizes, 0.3, 0.7).total
        assert b == pytest.approx(a, rel=1e-11)
    np.testing.assert_allclose(comp.gram, X.T @ X, rtol=1e-10, atol=1e-9)
    assert comp.zz == pytest.approx(np.sum(Z**2)) and comp.yy == pytest.approx(np.sum(Y**2))


def test_compressed_form_with_more_features_than_samples(rng):
    X, Y = rng.standard_normal((6, 10)), rng.standard_normal((6, 2))
    Z = np.eye(3)[[0, 1, 2, 0, 1, 2]]
    comp = LeastSquaresData.compressed(X, Y, Z)
    assert comp.A.shape == (6, 10)  # R is min(n, d) × d
    V, U = rng.standard_normal((10, 3)), rng.standard_normal((3, 2))
    p_raw = TRALProblem(LeastSquaresData.raw(X, Y, Z), (4, 6), 0.1, 0.1)
    p_cmp = TRALProblem(comp, (4, 6), 0.1, 0.1)
    assert p_cmp.objective(V, U) == pytest.approx(p_raw.objective(V, U), rel=1e-11)


def test_norms_values_and_subgradients(rng):
    sizes = (2, 3)
    V = rng.standard_normal((5, 3))
    U = rng.standard_normal((3, 2))
    R, A = RNorm(sizes), ANorm(sizes)
    by_hand = sum(np.linalg.norm(V[:2, i]) + np.linalg.norm(V[2:, i]) for i in range(3))
    assert R.value(V) == pytest.approx(by_hand)
    W = V @ U
    assert A.value(V, U) == pytest.approx(np.linalg.norm(W[:2]) + np.linalg.norm(W[2:]))
    # Subgradients at a point where every block is non-zero are gradients: check numerically.
    h = 1e-6
    E = rng.standard_normal(V.shape)
    fd_r = (R.value(V + h * E) - R.value(V - h * E)) / (2 * h)
    assert np.sum(R.subgradient(V) * E) == pytest.approx(fd_r, rel=1e-6)
    fd_a = (A.value(V + h * E, U) - A.value(V - h * E, U)) / (2 * h)
    assert np.sum(A.subgradient_v(V, U) * E) == pytest.approx(fd_a, rel=1e-6)
    F = rng.standard_normal(U.shape)
    fd_u = (A.value(V, U + h * F) - A.value(V, U - h * F)) / (2 * h)
    assert np.sum(A.subgradient_u(V, U) * F) == pytest.approx(fd_u, rel=1e-6)


def test_r_prox_is_block_soft_thresholding(rng):
    sizes = (2, 2)
    V = np.array([[3.0, 0.1], [4.0, 0.1], [0.0, 1.0], [0.0, 0.0]])
    P = RNorm(sizes).prox(V, 1.0)
    np.testing.assert_allclose(P[:2, 0], [3 * 0.8, 4 * 0.8])  # ‖(3,4)‖ = 5 → scale 4/5
    np.testing.assert_allclose(P[:2, 1], 0.0)  # norm 0.14 < 1 → zero
    np.testing.assert_allclose(P[2:, 1], 0.0)  # norm exactly 1 → zero

    # The prox minimises ½‖P − V‖² + t‖P‖_R: no random point does better.
    def val(Q):
        return 0.5 * np.sum((Q - V) ** 2) + RNorm(sizes).value(Q)

    for _ in range(200):
        assert val(P) <= val(P + 0.05 * rng.standard_normal(V.shape)) + 1e-12


def test_ball_constrained_lstsq_matches_brute_force(rng):
    from convexterrain.tral import ball_constrained_lstsq

    A, U = rng.standard_normal((3, 4)), rng.standard_normal((4, 2))
    for lam in (0.1, 1.0, 50.0):
        G, val = ball_constrained_lstsq(A, U, lam)
        assert np.linalg.norm(G) <= 1 + 1e-9
        assert np.linalg.norm(A + lam * G @ U.T) == pytest.approx(val, rel=1e-9)
        for _ in range(300):
            H = rng.standard_normal(G.shape)
            H /= max(1.0, np.linalg.norm(H))
            assert val <= np.linalg.norm(A + lam * H @ U.T) + 1e-9


@pytest.mark.parametrize(
    "bad, match",
    [
        ({"X": np.full((4, 3), np.nan)}, "NaN"),
        ({"Y": np.zeros((5, 1))}, "rows"),
        ({"sizes": (2, 2)}, "sum to 4"),
        ({"sizes": (3, 0)}, "at least one feature"),
        ({"V": np.zeros((2, 2))}, "V must have shape"),
        ({"lam1": -1.0}, "lam1"),
    ],
)
def test_objective_rejects_bad_input(bad, match):
    args = {
        "V": np.zeros((3, 2)),
        "U": np.zeros((2, 1)),
        "X": np.ones((4, 3)),
        "Y": np.zeros((4, 1)),
        "Z": np.eye(2)[[0, 1, 0, 1]],
        "sizes": (2, 1),
        "lam1": 0.1,
        "lam2": 0.1,
    }
    args.update(bad)
    with pytest.raises(ct.DataError, match=match):
        ct.tral_objective(
            args["V"], args["U"], args["X"], args["Y"], args["Z"], args["sizes"], args["lam1"], args["lam2"]
        )


def test_subdiff_distances_vanish_at_the_optimum_only(small, rng):
    X, Y, Z, sizes = small
    lam, tol = 40.0, 1e-7  # solvers leave "zero" blocks at ~1e-10, hence zero_tol
    R, A = RNorm(sizes), ANorm(sizes)
    Vr = ct.representation_learning(X, Z, sizes, lam, solver="mm")
    assert not R.generalized_support(Vr, tol).all()  # λ1 = 40 zeroes some (modality, class) blocks
    assert R.generalized_support(Vr).all()  # ... to rounding only, not exactly
    assert R.subdiff_distance(Vr, 2 * X.T @ (X @ Vr - Z), lam, tol).max() < 1e-3 * lam
    Vp = Vr + 1e-2 * rng.standard_normal(Vr.shape)
    assert R.subdiff_distance(Vp, 2 * X.T @ (X @ Vp - Z), lam, tol).max() > 1e-2 * lam

    # The V-step with the A-norm only (λ1 = 0).
    def grad(V, U):
        return 2 * X.T @ (X @ V - Z) + 2 * X.T @ (X @ V @ U - Y) @ U.T

    U = rng.standard_normal((Z.shape[1], Y.shape[1]))
    Va = ct.solve_v_step(X, Y, Z, U, sizes, 0.0, lam, solver="clarabel")
    assert not A.generalized_support(Va, U, tol).all()
    assert A.subdiff_distance_v(Va, U, grad(Va, U), lam, tol).max() < 1e-3 * lam
    Vq = Va + 1e-2 * rng.standard_normal(Va.shape)
    assert A.subdiff_distance_v(Vq, U, grad(Vq, U), lam, tol).max() > 1e-2 * lam


def test_subdiff_distance_at_a_zero_block_by_hand():
    R = RNorm((2,))
    V = np.zeros((2, 1))
    grad = np.array([[3.0], [4.0]])  # ‖grad‖ = 5
    assert R.subdiff_distance(V, grad, 2.0)[0, 0] == pytest.approx(3.0)  # 5 − λ
    assert R.subdiff_distance(V, grad, 7.0)[0, 0] == 0.0  # inside the ball
    A = ANorm((2,))
    # V^jU = 0 with U = [1]: min over ‖Γ‖ ≤ 1 of ‖grad + λΓ‖ = max(0, 5 − λ).
    assert A.subdiff_distance_v(V, np.ones((1, 1)), grad, 2.0)[0] == pytest.approx(3.0)
    assert A.subdiff_distance_v(V, np.ones((1, 1)), grad, 9.0)[0] == pytest.approx(0.0, abs=1e-12)


def test_a_prox_in_w_space(rng):
    sizes = (2, 3)
    A = ANorm(sizes)
    W = rng.standard_normal((5, 2))
    P = A.prox_w(W, 1.0)
    for g in (slice(0, 2), slice(2, 5)):
        nrm = np.linalg.norm(W[g])
        np.testing.assert_allclose(P[g], max(0.0, 1 - 1.0 / nrm) * W[g])

    def val(Q):
        return 0.5 * np.sum((Q - W) ** 2) + A.value(Q, np.eye(2))

    for _ in range(200):
        assert val(P) <= val(P + 0.05 * rng.standard_normal(W.shape)) + 1e-12
