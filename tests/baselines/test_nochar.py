import numpy as np
import pytest

from convexterrain import DataError
from convexterrain.baselines.nochar import NoChar


def test_hard_reading_outputs_the_class_mean_control(runs_dataset):
    ds = runs_dataset
    est = NoChar(C=1.0).fit(ds.X, ds.Y, ds.terrain, ds.modality_sizes)
    means = np.stack([ds.Y[ds.terrain == t].mean(axis=0) for t in range(4)])
    np.testing.assert_allclose(est.controls_, means)
    pred_t = est.predict_terrain(ds.X)
    assert np.mean(pred_t == ds.terrain) > 0.95  # separable terrains
    np.testing.assert_allclose(est.predict(ds.X), means[pred_t])


def test_expected_reading_is_the_probability_weighted_control(runs_dataset):
    ds = runs_dataset
    est = NoChar(output="expected").fit(ds.X, ds.Y, ds.terrain)
    P = est.classifier_.predict_proba(ds.X[:5])
    np.testing.assert_allclose(est.predict(ds.X[:5]), P @ est.controls_)


def test_labels_need_not_be_contiguous(runs_dataset):
    ds = runs_dataset
    est = NoChar().fit(ds.X, ds.Y, ds.terrain * 10 + 3)
    assert set(est.predict_terrain(ds.X)) <= {3, 13, 23, 33}


@pytest.mark.parametrize("change, match", [
    (lambda X, Y, t: (np.where(np.arange(X.size).reshape(X.shape) == 0, np.nan, X), Y, t), "NaN"),
    (lambda X, Y, t: (X, Y[:-1], t), "rows"),
    (lambda X, Y, t: (X, Y, np.zeros_like(t)), "single class"),
    (lambda X, Y, t: (X, Y, t.astype(float) + 0.5), "integers"),
])
def test_bad_input_is_a_data_error(runs_dataset, change, match):
    X, Y, t = change(runs_dataset.X.copy(), runs_dataset.Y, runs_dataset.terrain)
    with pytest.raises(DataError, match=match):
        NoChar().fit(X, Y, t)


def test_predict_checks_fit_and_width(runs_dataset):
    ds = runs_dataset
    with pytest.raises(DataError, match="not fitted"):
        NoChar().predict(ds.X)
    est = NoChar().fit(ds.X, ds.Y, ds.terrain)
    with pytest.raises(DataError, match="features"):
        est.predict(ds.X[:, :-1])
    with pytest.raises(DataError, match="output"):
        NoChar(output="soft").fit(ds.X, ds.Y, ds.terrain)
    with pytest.raises(DataError, match="modality sizes"):
        NoChar().fit(ds.X, ds.Y, ds.terrain, modality_sizes=(1, 2))
