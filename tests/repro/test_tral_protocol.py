import numpy as np
import pytest

from convexterrain import DataError
from convexterrain.repro.tral_paper import METHODS
from convexterrain.repro.tral_protocol import (
    FeaturePrep,
    Split,
    TRALConfig,
    check_split,
    familiar_splits,
    run_fold,
    unfamiliar_splits,
)


def test_familiar_splits_are_run_disjoint_and_cover_every_terrain(runs_dataset):
    ds = runs_dataset
    splits = familiar_splits(ds, n_folds=2, seed=3)
    assert np.all(sum(s.test.astype(int) for s in splits) == 1)  # every row tested exactly once
    for s in splits:
        assert not set(ds.run_ids[s.train]) & set(ds.run_ids[s.test])
        assert np.all(s.train == ~s.test)
        assert set(ds.terrain[s.test]) == set(range(4))  # every fold tests every terrain
        check_split(ds, s)


def test_unfamiliar_splits_hold_out_the_whole_terrain(runs_dataset):
    ds = runs_dataset
    splits = unfamiliar_splits(ds)
    assert [s.held_out for s in splits] == list(ds.terrain_names)
    for t, s in enumerate(splits):
        assert not np.any(ds.terrain[s.train] == t)
        assert np.all(ds.terrain[s.test] == t)
        check_split(ds, s)


def test_check_split_rejects_leaks(runs_dataset):
    ds = runs_dataset
    everything = np.ones(ds.n_samples, bool)
    with pytest.raises(DataError, match="in train and test"):
        check_split(ds, Split("familiar", 0, everything, ds.run_ids == 0))
    train = ds.run_ids != 0  # run 0 out, but terrain 0 still in training
    with pytest.raises(DataError, match="held-out terrain"):
        check_split(ds, Split("unfamiliar", 0, train, ~train, held_out=ds.terrain_names[0]))
    with pytest.raises(DataError, match="fewer than n_folds"):
        familiar_splits(ds, n_folds=5)


def test_feature_prep_drops_constant_and_redundant_columns(rng):
    X = rng.standard_normal((50, 5))
    hist = rng.random((50, 3))
    hist /= hist.sum(axis=1, keepdims=True)  # bins sum to one: one is redundant
    X = np.column_stack([X, np.full(50, 2.0), hist])  # modalities (5, 1+3) -> the constant goes too
    prep = FeaturePrep(X, (5, 4))
    assert prep.sizes == (5, 2)
    Xt = prep.transform(X)
    np.testing.assert_allclose(Xt.mean(axis=0), 0.0, atol=1e-12)
    np.testing.assert_allclose(Xt.std(axis=0), 1.0)
    assert np.linalg.matrix_rank(Xt) == Xt.shape[1]
    with pytest.raises(DataError, match="no informative column"):
        FeaturePrep(np.column_stack([X[:, :5], np.ones(50)]), (5, 1))


def test_run_fold_scores_only_test_runs_and_records_tral_certificates(runs_dataset):
    ds = runs_dataset
    split = familiar_splits(ds, n_folds=2, seed=0)[0]
    res = run_fold(ds, split, METHODS, TRALConfig(max_iter=30), seed=0)
    test_runs = set(np.unique(ds.run_ids[split.test]).tolist())
    for m in METHODS:
        scored = {r["run"] for r in res.runs if r["method"] == m}
        assert scored == test_runs
    tral = [f for f in res.fits if f["method"] in ("lambda12=0", "lambda1=0", "lambda2=0", "TRAL")]
    assert len(tral) == 4
    for f in tral:
        assert f["solver"] == "mm" and f["certified"] in ("yes", "NOT certified")
        assert np.isfinite(f["objective"]) and f["n_iter"] <= 30
        assert f["certified"] == ("yes" if max(f["v_step_relative_bound"], f["u_step_relative_bound"]) <= 1e-6
                                  else "NOT certified")
    # TRAL predicts the ground velocity much better than the training mean would (RMSE ≈ std)
    rmse = np.mean([r["rmse"] for r in res.runs if r["method"] == "TRAL"])
    assert rmse < 0.5 * ds.Y[:, 0].std()
    imp = [r for r in res.importance if r["method"] == "TRAL"]
    assert sum(r["terrain"] for r in imp) == pytest.approx(1.0)
