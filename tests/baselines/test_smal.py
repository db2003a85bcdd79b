import numpy as np
import pytest

from convexterrain import DataError
from convexterrain.baselines.smal import SMAL, window_means


def test_window_means_by_hand():
    X = np.array([[1.0], [3.0], [5.0], [7.0], [10.0], [20.0]])
    runs = np.array([0, 0, 0, 0, 1, 1])
    got = window_means(X, runs, 2)[:, 0]
    np.testing.assert_allclose(got, [1.0, 2.0, 4.0, 6.0, 10.0, 15.0])
    np.testing.assert_allclose(window_means(X, runs, 1), X)
    np.testing.assert_allclose(window_means(X, runs, 10)[:, 0], [1, 2, 3, 4, 10, 15])


def test_hmm_counts_and_belief(runs_dataset):
    ds = runs_dataset
    est = SMAL(window=3, lam=1.0).fit(ds.X, ds.Y, ds.terrain, ds.modality_sizes, run_ids=ds.run_ids)
    # 16 runs of 12 samples, one terrain each: 4 runs × 11 self-transitions per terrain, add-one smoothing.
    expected = np.full((4, 4), 1.0)
    expected[np.diag_indices(4)] += 44
    np.testing.assert_allclose(est.transition_, expected / expected.sum(axis=1, keepdims=True))
    np.testing.assert_allclose(est.initial_, np.full(4, 0.25))
    b = est.belief(ds.X, ds.run_ids)
    np.testing.assert_allclose(b.sum(axis=1), 1.0)
    assert np.mean(est.predict_terrain(ds.X, ds.run_ids) == ds.terrain) > 0.95
    # The decision is the belief-weighted demonstrated control.
    np.testing.assert_allclose(est.predict(ds.X, ds.run_ids), b @ est.controls_)


def test_belief_is_causal(runs_dataset):
    ds = runs_dataset
    est = SMAL(window=3).fit(ds.X, ds.Y, ds.terrain, ds.modality_sizes, run_ids=ds.run_ids)
    X2 = ds.X.copy()
    X2[11] += 100.0  # last sample of run 0 changes; nothing before it may change
    np.testing.assert_allclose(est.belief(X2, ds.run_ids)[:11], est.belief(ds.X, ds.run_ids)[:11])


def test_modality_sparse_perception(runs_dataset):
    # Only modality 0 carries the terrain; a large λ zeroes the other modalities' blocks.
    ds = runs_dataset
    est = SMAL(window=1, lam=60.0).fit(ds.X, ds.Y, ds.terrain, ds.modality_sizes, run_ids=ds.run_ids)
    norms = [np.linalg.norm(est.V_[a:b]) for a, b in ((0, 3), (3, 7), (7, 9))]
    assert norms[0] > 1e-3 and max(norms[1:]) < 1e-6 * norms[0]


def test_bad_input_is_a_data_error(runs_dataset):
    ds = runs_dataset
    with pytest.raises(DataError, match="run_ids"):
        SMAL().fit(ds.X, ds.Y, ds.terrain, run_ids=ds.run_ids[:-1])
    with pytest.raises(DataError, match="window"):
        SMAL(window=0).fit(ds.X, ds.Y, ds.terrain)
    with pytest.raises(DataError, match="lam"):
        SMAL(lam=-1.0).fit(ds.X, ds.Y, ds.terrain)
    with pytest.raises(DataError, match="not fitted"):
        SMAL().predict(ds.X)
