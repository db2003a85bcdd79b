"""The existence certificate of docs/mathematics.md §10 and the intercept treatments."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import convexterrain as ct
from convexterrain.data.synthetic import make_tral_instance
from convexterrain.estimators import ExistenceWarning
from convexterrain.solvers import solve
from convexterrain.tral import TRALProblem, tral_objective
from convexterrain.tral.existence import existence_certificate
from convexterrain.tral.intercept import intercept_data


@pytest.fixture(scope="module")
def ds():
    return make_tral_instance(n=400, modality_sizes=(5, 5, 5, 5), n_classes=3, n_controls=2, n_informative=2, seed=1)


def _problem(ds, mode, lam=0.1):
    X, Y, Z, sizes = intercept_data(ds.X, ds.Y, ds.Z, ds.modality_sizes, mode)
    return TRALProblem.from_arrays(X, Y, Z, sizes, lam, lam)


def test_rank_deficient_v_is_never_below_the_level(ds):
    """Part (i): rank(XV) < c implies F ≥ L_∞, for any U (Eckart–Young)."""
    p = _problem(ds, "bias")
    level = existence_certificate(p, 0.0).level
    rng = np.random.default_rng(0)
    V_ls = np.linalg.lstsq(p.data.A, p.data.Bz, rcond=None)[0]
    for _ in range(20):
        V = V_ls + 0.01 * rng.standard_normal(V_ls.shape)
        V[:, 2] = V[:, 0] + V[:, 1]  # rank 2 < c = 3
        U = 10 * rng.standard_normal((3, 2))
        assert p.objective(V, U) >= level * (1 - 1e-12)


def test_default_has_a_certified_minimiser_and_mm_stays_inside_the_bounds(ds):
    """Parts (ii)-(iii) on the default treatment: every iterate below L_∞ obeys the U bound."""
    p = _problem(ds, "bias")
    res = solve(p, "mm", tol=1e-10, max_iter=2000, keep_iterates=True)
    assert res.converged
    ex = existence_certificate(p, res.objective)
    assert ex.minimiser_exists, ex.summary()
    below = [(V, U) for V, U in res.iterates if p.objective(V, U) < ex.level]
    assert below  # the iterates enter the sublevel set and stay there (mm is monotone)
    ex_first = existence_certificate(p, p.objective(*below[0]))
    for V, U in below:
        assert np.linalg.norm(U) <= ex_first.u_bound
        assert np.linalg.svd(p.data.A @ V, compute_uv=False)[-1] >= ex_first.sigma_lower


def test_centred_problem_has_level_at_the_loss_infimum(ds):
    """§9: a centred Z has σ_c(QᵀZ) = 0, so no point can certify existence."""
    p = _problem(ds, "centre")
    res = solve(p, "mm", tol=1e-10, max_iter=300)
    ex = existence_certificate(p, res.objective)
    assert ex.level == pytest.approx(p.data.cz + p.data.cy, rel=1e-9)
    assert not ex.bounded and not ex.minimiser_exists


def test_naive_intercepts_reduce_to_the_centred_problem(ds):
    """Centring X only (Z one-hot, Y raw) is the centred F plus a constant (docs/mathematics.md §10)."""
    Xc = ds.X - ds.X.mean(0)
    Yc, Zc = ds.Y - ds.Y.mean(0), ds.Z - ds.Z.mean(0)
    rng = np.random.default_rng(2)
    diffs = []
    for _ in range(5):
        V, U = rng.standard_normal((20, 3)), rng.standard_normal((3, 2))
        diffs.append(tral_objective(V, U, Xc, ds.Y, ds.Z, ds.modality_sizes, 0.1, 0.1)
                     - tral_objective(V, U, Xc, Yc, Zc, ds.modality_sizes, 0.1, 0.1))
    np.testing.assert_allclose(diffs, diffs[0], rtol=1e-9)


def test_estimator_intercept_modes(ds):
    with warnings.catch_warnings():
        warnings.simplefilter("error", ExistenceWarning)
        est = ct.TRAL().fit(ds.X, ds.Y, ds.terrain, ds.modality_sizes)  # default: no warning
    assert est.existence_.minimiser_exists and est.converged_
    assert est.intercept_.shape == (3,)
    # The intercept is needed: shift the controls and the features; without it the fit degrades.
    Ys, Xs = ds.Y + 3.0, ds.X + 2.0
    with_b = ct.TRAL().fit(Xs, Ys, ds.terrain, ds.modality_sizes)
    without = ct.TRAL(fit_intercept=False).fit(Xs, Ys, ds.terrain, ds.modality_sizes)
    assert with_b.score(Xs, Ys) > without.score(Xs, Ys) + 0.05
    np.testing.assert_allclose(with_b.predict(Xs), (Xs @ with_b.V_ + with_b.intercept_) @ with_b.U_)
    with pytest.warns(ExistenceWarning, match="§9"):
        cen = ct.TRAL(fit_intercept="centre").fit(ds.X, ds.Y, ds.terrain, ds.modality_sizes)
    Xc = ds.X - ds.X.mean(0)
    np.testing.assert_allclose(cen.predict(ds.X), Xc @ cen.V_ @ cen.U_ + ds.Y.mean(0))
    np.testing.assert_allclose(cen.decision_function(ds.X), Xc @ cen.V_ + ds.Z.mean(0))
    none = ct.TRAL(fit_intercept=False).fit(ds.X, ds.Y, ds.terrain, ds.modality_sizes)
    assert np.all(none.intercept_ == 0)
    with pytest.raises(ValueError, match="fit_intercept"):
        ct.TRAL(fit_intercept="mean").fit(ds.X, ds.Y, ds.terrain, ds.modality_sizes)
