"""Reference regressors of the TRAL tables: correct fits, and they never see a test run."""

import numpy as np
import pytest

from convexterrain import DataError
from convexterrain.repro import tral_reference
from convexterrain.repro.tral_protocol import (
    FeaturePrep,
    TRALConfig,
    familiar_splits,
    run_fold,
    unfamiliar_splits,
)
from convexterrain.repro.tral_reference import (
    GlobalMean,
    GroupLasso,
    HistGB,
    OracleMean,
    Ridge,
    reference_rows,
)


def _rows(X):
    return {row.tobytes() for row in np.ascontiguousarray(X)}


@pytest.mark.parametrize("make_splits", [lambda ds: familiar_splits(ds, 2, 0)[:1],
                                         lambda ds: unfamiliar_splits(ds)[:1]])
def test_reference_regressors_never_see_a_test_run(runs_dataset, monkeypatch, make_splits):
    """A spy in place of every reference regressor records the rows it is fitted on."""
    seen: list[tuple[str, np.ndarray, np.ndarray]] = []

    def spy(cls, name):
        class Spy(cls):
            def fit(self, X, Y, terrain, modality_sizes=None):
                seen.append((name, np.array(X), np.array(terrain)))
                return super().fit(X, Y, terrain, modality_sizes)
        return Spy

    for name, cls in list(tral_reference.ESTIMATORS.items()):
        monkeypatch.setitem(tral_reference.ESTIMATORS, name, spy(cls, name))
    monkeypatch.setattr(tral_reference, "HistGB", spy(HistGB, "HistGB"))
    ds = runs_dataset
    for split in make_splits(ds):
        seen.clear()
        methods = reference_rows(split.protocol)
        res = run_fold(ds, split, methods, TRALConfig(max_iter=3, certify=False))
        prep = FeaturePrep(ds.X[split.train], ds.modality_sizes)
        train, test = _rows(prep.transform(ds.X[split.train])), _rows(prep.transform(ds.X[split.test]))
        assert train and test and not train & test
        assert {name for name, _, _ in seen} == set(methods)
        # every fit (validation grid points included) saw training rows only
        for name, X, _ in seen:
            rows = _rows(X)
            assert rows <= train and not rows & test, name
        # grids are searched by validation: more fits than methods, some on part of the training rows
        assert len(seen) > len(methods) and any(len(_rows(X)) < len(train) for _, X, _ in seen)
        assert {r["method"] for r in res.runs} == set(methods)


def test_oracle_is_only_in_the_familiar_protocol():
    assert "OracleMean" in reference_rows("familiar") and "OracleMean" not in reference_rows("unfamiliar")


def test_global_and_oracle_means(runs_dataset):
    ds = runs_dataset
    g = GlobalMean().fit(ds.X, ds.Y, ds.terrain)
    assert np.allclose(g.predict(ds.X[:3]), ds.Y.mean(axis=0))
    o = OracleMean().fit(ds.X, ds.Y, ds.terrain)
    pred = o.predict(ds.X, terrain=ds.terrain)
    for t in range(4):
        assert np.allclose(pred[ds.terrain == t], ds.Y[ds.terrain == t].mean(axis=0))
    with pytest.raises(DataError, match="oracle"):
        o.predict(ds.X)
    keep = ds.terrain != 2
    o2 = OracleMean().fit(ds.X[keep], ds.Y[keep], ds.terrain[keep])
    with pytest.raises(DataError, match="no training rows"):
        o2.predict(ds.X, terrain=ds.terrain)


def test_group_lasso_solves_the_group_lasso(rng):
    """Optimality (subgradient) conditions of min ||XW - Yc||^2 + lam sum_j ||W_j||_F."""
    n, sizes = 200, (3, 4, 2)
    X = rng.standard_normal((n, sum(sizes)))
    X -= X.mean(axis=0)
    W_true = np.zeros((9, 2))
    W_true[:3] = rng.standard_normal((3, 2))  # only the first modality matters
    Y = X @ W_true + 0.5 + 0.1 * rng.standard_normal((n, 2))
    gl = GroupLasso(lam_ratio=0.1).fit(X, Y, np.arange(n) % 2, sizes)
    Yc = Y - Y.mean(axis=0)
    grad = 2 * X.T @ (X @ gl.coef_ - Yc)
    starts = np.cumsum((0,) + sizes)
    for a, b in zip(starts[:-1], starts[1:]):
        Wj, gj = gl.coef_[a:b], grad[a:b]
        if np.any(Wj):
            assert np.allclose(gj, -gl.lam_ * Wj / np.linalg.norm(Wj), atol=1e-5 * gl.lam_)
        else:
            assert np.linalg.norm(gj) <= gl.lam_ * (1 + 1e-8)
    assert gl.selected_[0] and not gl.selected_[2]
    assert np.allclose(gl.predict(X[:5]).mean(), (X[:5] @ gl.coef_ + Y.mean(axis=0)).mean())
    big = GroupLasso(lam_ratio=1.0).fit(X, Y, np.arange(n) % 2, sizes)
    assert not np.any(big.coef_) and np.allclose(big.predict(X), Y.mean(axis=0))  # lam_max: all zero


def test_ridge_and_boosting_predict_controls(runs_dataset):
    ds = runs_dataset
    r = Ridge(alpha=1.0).fit(ds.X, ds.Y, ds.terrain)
    assert r.predict(ds.X).shape == ds.Y.shape
    assert np.sqrt(np.mean((r.predict(ds.X)[:, 0] - ds.Y[:, 0]) ** 2)) < 0.2
    h = HistGB(max_iter=20, controls=(0,)).fit(ds.X, ds.Y, ds.terrain)
    pred = h.predict(ds.X)
    assert np.allclose(pred[:, 1], ds.Y[:, 1].mean())  # not boosted: the training mean
    assert np.sqrt(np.mean((pred[:, 0] - ds.Y[:, 0]) ** 2)) < np.std(ds.Y[:, 0])
    with pytest.raises(DataError):
        Ridge(alpha=-1.0).fit(ds.X, ds.Y, ds.terrain)
    with pytest.raises(DataError):
        HistGB(controls=(5,)).fit(ds.X, ds.Y, ds.terrain)
