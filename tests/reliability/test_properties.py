"""Property-based tests of the public API over hostile shapes and scales (issue 14, deliverable 1).

Instances are drawn with random n (1 up), modality partitions (one modality up), one or
several classes and outputs, d > n, constant and duplicate features, duplicate rows, and
feature scales from 1e-6 to 1e6. Invariants: the objective is finite and equals its
definition written out with loops; ``mm`` never increases it beyond the smoothing bound;
certificates are never below the true gap where the minimum is known in closed form;
predictions have the right shape; fitting twice gives the same result, bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import convexterrain as ct
from convexterrain.solvers import solve
from convexterrain.verification import certify_representation, certify_u_step, certify_v_step

SETTINGS = settings(deadline=None, max_examples=25, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def instances(draw, min_n: int = 1, min_classes: int = 1):
    """(X, Y, Z, labels, sizes) with the degeneracies of the module docstring."""
    sizes = tuple(draw(st.lists(st.integers(1, 4), min_size=1, max_size=4)))
    d = sum(sizes)
    c = draw(st.integers(min_classes, 3))
    n = draw(st.integers(max(min_n, c), 24))
    r = draw(st.integers(1, 2))
    scale = draw(st.sampled_from([1e-6, 1e-3, 1.0, 1e3, 1e6]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    X = scale * rng.standard_normal((n, d))
    if d > 1 and draw(st.booleans()):  # duplicate feature
        X[:, d - 1] = X[:, 0]
    if draw(st.booleans()):  # constant feature
        X[:, 0] = scale
    if n > 1 and draw(st.booleans()):  # duplicate row
        X[n - 1] = X[0]
    labels = np.concatenate([np.arange(c), rng.integers(0, c, n - c)])
    Z = np.eye(c)[labels]
    Y = rng.standard_normal((n, r))
    return X, Y, Z, labels, sizes


lams = st.sampled_from([0.0, 1e-3, 0.1, 10.0])


def objective_by_definition(V, U, X, Y, Z, sizes, lam1, lam2) -> float:
    """Eq. (4) written out term by term with explicit loops over classes and modalities."""
    edges = np.cumsum((0,) + tuple(sizes))
    rep = sum((X[k] @ V - Z[k]) @ (X[k] @ V - Z[k]) for k in range(X.shape[0]))
    beh = sum((X[k] @ V @ U - Y[k]) @ (X[k] @ V @ U - Y[k]) for k in range(X.shape[0]))
    r_norm = sum(np.sqrt(sum(V[a, i] ** 2 for a in range(edges[j], edges[j + 1])))
                 for i in range(V.shape[1]) for j in range(len(sizes)))
    W = V @ U
    a_norm = sum(np.sqrt(sum(W[a, k] ** 2 for a in range(edges[j], edges[j + 1]) for k in range(W.shape[1])))
                 for j in range(len(sizes)))
    return float(rep + beh + lam1 * r_norm + lam2 * a_norm)


@SETTINGS
@given(inst=instances(), lam1=lams, lam2=lams, seed=st.integers(0, 1000))
def test_objective_is_finite_and_matches_its_definition(inst, lam1, lam2, seed):
    X, Y, Z, _, sizes = inst
    rng = np.random.default_rng(seed)
    V = rng.standard_normal((X.shape[1], Z.shape[1]))
    U = rng.standard_normal((Z.shape[1], Y.shape[1]))
    F = ct.tral_objective(V, U, X, Y, Z, sizes, lam1, lam2)
    assert np.isfinite(F)
    assert F == pytest.approx(objective_by_definition(V, U, X, Y, Z, sizes, lam1, lam2), rel=1e-9)
    # The compressed (thin-QR) form every solver uses gives the same F.
    prob = ct.TRALProblem.from_arrays(X, Y, Z, sizes, lam1, lam2)
    assert prob.objective(V, U) == pytest.approx(F, rel=1e-9, abs=1e-9 * max(1.0, F))


@SETTINGS
@given(inst=instances(), lam1=lams, lam2=lams)
def test_mm_never_increases_the_objective(inst, lam1, lam2):
    X, Y, Z, _, sizes = inst
    prob = ct.TRALProblem.from_arrays(X, Y, Z, sizes, lam1, lam2)
    eps = 1e-8
    res = solve(prob, "mm", max_iter=25, tol=0.0, eps=eps)
    h = np.asarray(res.history)
    assert np.all(np.isfinite(h))
    c, m = Z.shape[1], len(sizes)
    # F ≤ F_ε ≤ F + ε(λ1 c m + λ2 m) (docs/mathematics.md §5), plus rounding of F itself.
    slack = eps * (lam1 * c * m + lam2 * m) + 1e-9 * np.maximum(1.0, np.abs(h[:-1]))
    assert np.all(np.diff(h) <= slack), np.diff(h).max()


@SETTINGS
@given(inst=instances(), seed=st.integers(0, 1000), spread=st.sampled_from([1e-6, 1e-2, 1.0]))
def test_least_squares_certificate_is_never_below_the_true_gap(inst, seed, spread):
    # λ1 = 0: Eq. (1) is least squares, whose minimum is known in closed form (lstsq on X).
    X, _, Z, _, sizes = inst
    rng = np.random.default_rng(seed)
    V_opt = np.linalg.lstsq(X, Z, rcond=None)[0]
    f_min = float(np.sum((X @ V_opt - Z) ** 2))
    V = V_opt + spread * rng.standard_normal(V_opt.shape) / max(1.0, float(np.abs(X).max()))
    true_gap = float(np.sum((X @ V - Z) ** 2)) - f_min
    rep = certify_representation(V, X, Z, sizes, 0.0)
    # The exact minimum itself carries rounding of order 1e-12 · ‖Z‖²: allow it.
    assert rep.bound >= true_gap - 1e-9 * max(1.0, f_min), (rep.bound, true_gap)


@SETTINGS
@given(inst=instances(), seed=st.integers(0, 1000), factor=st.sampled_from([1.0, 1.5, 100.0]))
def test_certificate_above_the_zero_threshold_is_never_below_the_true_gap(inst, seed, factor):
    # λ1 ≥ max 2‖X_gᵀ z_i‖: the minimum of Eq. (3) is ‖Z‖², attained at V = 0 (screening.py).
    X, _, Z, _, sizes = inst
    edges = np.cumsum((0,) + sizes)
    B = X.T @ Z
    lam1 = factor * 2 * max(np.linalg.norm(B[edges[j]:edges[j + 1], i]) for j in range(len(sizes))
                            for i in range(Z.shape[1]))
    if lam1 == 0:
        return
    V0 = ct.representation_learning(X, Z, sizes, lam1, "mm")
    assert np.all(V0 == 0.0)  # exact zeros, not IRLS's ε-sized blocks
    assert certify_representation(V0, X, Z, sizes, lam1).ok
    V = np.random.default_rng(seed).standard_normal(V0.shape) / max(1.0, float(np.abs(X).max()))
    f = float(np.sum((X @ V - Z) ** 2)) + lam1 * sum(
        np.linalg.norm(V[edges[j]:edges[j + 1], i]) for j in range(len(sizes)) for i in range(V.shape[1]))
    true_gap = f - float(np.sum(Z**2))
    rep = certify_representation(V, X, Z, sizes, lam1)
    assert rep.bound >= true_gap - 1e-9 * max(1.0, f), (rep.bound, true_gap)


@SETTINGS
@given(inst=instances(), seed=st.integers(0, 1000))
def test_v_step_certificate_without_penalty_is_never_below_the_true_gap(inst, seed):
    # λ = 0: min_V ‖XV − Z‖² + ‖XVU − Y‖² has V* = X⁺ (Z + YUᵀ)(I + UUᵀ)⁻¹ (normal equations).
    X, Y, Z, _, sizes = inst
    rng = np.random.default_rng(seed)
    U = rng.standard_normal((Z.shape[1], Y.shape[1]))
    M = np.eye(Z.shape[1]) + U @ U.T
    V_opt = np.linalg.lstsq(X, np.linalg.solve(M, (Z + Y @ U.T).T).T, rcond=None)[0]

    def f(V):
        return float(np.sum((X @ V - Z) ** 2) + np.sum((X @ V @ U - Y) ** 2))

    V = V_opt + rng.standard_normal(V_opt.shape) / max(1.0, float(np.abs(X).max()))
    true_gap = f(V) - f(V_opt)
    rep = certify_v_step(V, U, X, Y, Z, sizes, 0.0, 0.0)
    assert rep.bound >= true_gap - 1e-9 * max(1.0, f(V_opt)), (rep.bound, true_gap)


@SETTINGS
@given(inst=instances(), seed=st.integers(0, 1000))
def test_u_step_certificate_without_penalty_is_never_below_the_true_gap(inst, seed):
    # λ2 = 0: min_U ‖XVU − Y‖² is least squares in U, U* = (XV)⁺ Y.
    X, Y, Z, _, sizes = inst
    rng = np.random.default_rng(seed)
    V = rng.standard_normal((X.shape[1], Z.shape[1]))
    XV = X @ V
    U_opt = np.linalg.lstsq(XV, Y, rcond=None)[0]
    f_min = float(np.sum((XV @ U_opt - Y) ** 2))
    U = U_opt + rng.standard_normal(U_opt.shape) / max(1.0, float(np.abs(XV).max()))
    true_gap = float(np.sum((XV @ U - Y) ** 2)) - f_min
    rep = certify_u_step(V, U, X, Y, sizes, 0.0)
    assert rep.bound >= true_gap - 1e-9 * max(1.0, f_min), (rep.bound, true_gap)


@SETTINGS
@given(inst=instances(min_n=2, min_classes=2), lam1=lams, lam2=lams,
       solver=st.sampled_from(["mm", "paper"]), intercept=st.booleans())
def test_predictions_have_the_right_shape_and_refitting_is_bit_identical(inst, lam1, lam2, solver, intercept):
    X, Y, _, labels, sizes = inst
    names = np.array(["concrete", "grass", "mud"])[labels]  # string labels: the scikit-learn rule
    est = ct.TRAL(lam1=lam1, lam2=lam2, solver=solver, max_iter=30, fit_intercept=intercept)
    est.fit(X, Y, names, sizes)
    assert est.predict(X).shape == Y.shape
    assert est.decision_function(X).shape == (X.shape[0], len(est.classes_))
    pred = est.predict_terrain(X)
    assert pred.shape == (X.shape[0],) and set(pred) <= set(names)
    assert np.all(np.isfinite(est.predict(X)))
    again = ct.TRAL(**est.get_params()).fit(X, Y, names, sizes)
    assert np.array_equal(again.V_, est.V_) and np.array_equal(again.U_, est.U_)
    assert again.history_ == est.history_


@SETTINGS
@given(inst=instances(min_n=1, min_classes=1))
def test_one_class_is_refused_by_the_estimator(inst):
    X, Y, _, _, sizes = inst
    with pytest.raises(ct.DataError, match="single class"):
        ct.TRAL().fit(X, Y, np.zeros(X.shape[0], dtype=int), sizes)


@SETTINGS
@given(labels=st.one_of(st.lists(st.text(max_size=4), min_size=1, max_size=30),
                        st.lists(st.integers(-2**40, 2**40), min_size=1, max_size=30),
                        st.lists(st.booleans(), min_size=1, max_size=30)))
def test_label_encoding_round_trips_any_discrete_labels(labels):
    from convexterrain._validation import encode_labels

    classes, codes = encode_labels(labels, len(labels))
    assert list(classes[codes]) == list(labels)
    assert list(classes) == sorted(set(labels))


def _any_array():
    from hypothesis.extra import numpy as hnp

    dtypes = st.one_of(hnp.scalar_dtypes(), hnp.unicode_string_dtypes(max_len=3), hnp.byte_string_dtypes(max_len=3))
    return hnp.arrays(dtype=dtypes, shape=hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=6))


@SETTINGS
@given(X=_any_array(), Y=_any_array(), terrain=_any_array(), which=st.sampled_from(["X", "Y", "terrain"]))
def test_arbitrary_arrays_give_a_fit_or_a_data_error(X, Y, terrain, which):
    # One argument arbitrary (any dtype, shape, values), the others valid for it when possible.
    n = X.shape[0] if which == "X" and X.ndim >= 1 else 6
    args = {"X": np.random.default_rng(0).standard_normal((n, 3)), "Y": np.ones((n, 1)),
            "terrain": np.arange(n) % 2}
    args[which] = {"X": X, "Y": Y, "terrain": terrain}[which]
    d = args["X"].shape[1] if args["X"].ndim == 2 else 3
    try:
        est = ct.TRAL(max_iter=3).fit(args["X"], args["Y"], args["terrain"], (d,))
    except ct.DataError:
        return
    assert np.all(np.isfinite(est.predict(args["X"])))
