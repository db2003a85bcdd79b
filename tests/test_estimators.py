import numpy as np
import pytest

import convexterrain as ct
from convexterrain.data.synthetic import make_tral_instance


@pytest.fixture(scope="module")
def ds():
    return make_tral_instance(n=300, modality_sizes=(5, 5, 5, 5, 5), n_classes=4, n_controls=2, n_informative=2, seed=7)


def test_fit_attributes_and_predictions(ds):
    est = ct.TRAL().fit(ds.X, ds.Y, ds.terrain, ds.modality_sizes)
    assert est.V_.shape == (25, 4) and est.U_.shape == (4, 2)
    assert est.converged_ and est.n_iter_ == len(est.history_) - 1
    # Default intercept: a constant feature as a one-feature modality (docs/mathematics.md §10).
    Xb = np.hstack([ds.X, np.ones((300, 1))])
    Vb = np.vstack([est.V_, est.intercept_])
    assert est.objective_ == pytest.approx(ct.tral_objective(Vb, est.U_, Xb, ds.Y, ds.Z, (*ds.modality_sizes, 1),
                                                             0.1, 0.1), rel=1e-12)
    np.testing.assert_allclose(est.predict(ds.X), (ds.X @ est.V_ + est.intercept_) @ est.U_)
    assert est.existence_.minimiser_exists, est.existence_.summary()
    assert est.predict(ds.X).shape == (300, 2)
    assert np.mean(est.predict_terrain(ds.X) == ds.terrain) > 0.9  # two informative modalities
    assert est.score(ds.X, ds.Y) > 0.5


def test_modality_importance_finds_informative_modalities(ds):
    imp = ct.TRAL(lam1=5.0, lam2=5.0).fit(ds.X, ds.Y, ds.terrain, ds.modality_sizes).modality_importance_
    for key in ("terrain", "behavior"):
        assert imp[key].shape == (5,) and imp[key].sum() == pytest.approx(1.0)
        assert imp[key][:2].min() > imp[key][2:].max()  # the first two modalities carry the signal


def test_labels_one_hot_and_arbitrary_ints_agree(ds):
    a = ct.TRAL().fit(ds.X, ds.Y, ds.terrain, ds.modality_sizes)
    b = ct.TRAL().fit(ds.X, ds.Y, ds.Z, ds.modality_sizes)
    c = ct.TRAL().fit(ds.X, ds.Y, ds.terrain * 10 + 3, ds.modality_sizes)
    np.testing.assert_allclose(a.V_, b.V_, atol=1e-10)
    np.testing.assert_allclose(a.V_, c.V_, atol=1e-10)
    assert set(c.predict_terrain(ds.X)) <= {3, 13, 23, 33}


def test_one_dimensional_y(ds):
    est = ct.TRAL().fit(ds.X, ds.Y[:, 0], ds.terrain, ds.modality_sizes)
    assert est.U_.shape == (4, 1) and est.predict(ds.X).shape == (300, 1)


def test_params_clone_and_variants():
    est = ct.TRAL(lam1=0.3, solver="paper")
    clone = type(est)(**est.get_params())
    assert clone.get_params() == est.get_params()
    assert repr(est) == "TRAL(lam1=0.3, solver='paper')"
    assert est.set_params(lam2=2.0).lam2 == 2.0
    with pytest.raises(ValueError, match="(?i)invalid parameter"):
        est.set_params(alpha=1)
    v = ct.TRAL.variant("lambda1=0")
    assert (v.lam1, v.lam2) == (0.0, 0.1)
    assert set(ct.VARIANTS) == {"lambda12=0", "lambda1=0", "lambda2=0", "tral"}
    with pytest.raises(ValueError, match="unknown variant"):
        ct.TRAL.variant("nope")


def test_no_intercept_mode(ds):
    est = ct.TRAL(fit_intercept=False).fit(ds.X, ds.Y, ds.terrain, ds.modality_sizes)
    np.testing.assert_allclose(est.predict(ds.X), ds.X @ est.V_ @ est.U_)
    assert est.objective_ == pytest.approx(
        ct.tral_objective(est.V_, est.U_, ds.X, ds.Y, ds.Z, ds.modality_sizes, 0.1, 0.1)
    )


@pytest.mark.parametrize(
    "kind, match",
    [
        ("nan", "NaN"),
        ("rows", "Y has"),
        ("sizes", "sum to"),
        ("single", "single class"),
        ("labels", "terrain has"),
        ("float_labels", "integers"),
    ],
)
def test_fit_rejects_bad_input(ds, kind, match):
    X, Y, t, sizes = ds.X.copy(), ds.Y, ds.terrain, ds.modality_sizes
    if kind == "nan":
        X[3, 2] = np.nan
    elif kind == "rows":
        Y = Y[:-1]
    elif kind == "sizes":
        sizes = (5, 5)
    elif kind == "single":
        t = np.zeros_like(t)
    elif kind == "labels":
        t = t[:-3]
    elif kind == "float_labels":
        t = t + 0.5
    with pytest.raises(ct.DataError, match=match):
        ct.TRAL().fit(X, Y, t, sizes)


def test_predict_checks(ds):
    with pytest.raises(ct.DataError, match="not fitted"):
        ct.TRAL().predict(ds.X)
    est = ct.TRAL().fit(ds.X, ds.Y, ds.terrain, ds.modality_sizes)
    with pytest.raises(ct.DataError, match="features"):
        est.predict(ds.X[:, :3])


def test_unknown_solver():
    with pytest.raises(ValueError, match="unknown solver"):
        ct.TRAL(solver="sgd").fit(np.ones((4, 2)), np.ones(4), np.array([0, 1, 0, 1]), (2,))
