"""Terrain models: Pearson's χ² test and sequential merging (PU paper Sec. IV-D, IV-E)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

from convexterrain.baselines import pu
from convexterrain.baselines.pu.terrain_models import assign


def direct_chi2(a, b):
    table = np.vstack([a, b]).astype(float)
    expected = table.sum(1, keepdims=True) * table.sum(0, keepdims=True) / table.sum()
    stat = ((table - expected) ** 2 / expected).sum()
    return stat, chi2.sf(stat, table.shape[1] - 1)


def test_statistic_and_p_value_equal_a_direct_computation():
    a, b = np.array([30, 12, 25, 40, 0]), np.array([22, 20, 31, 29, 0])  # the unseen word is dropped
    stat, p, dof = pu.chi2_homogeneity(a, b)
    s_ref, p_ref = direct_chi2(a[:4], b[:4])
    assert (stat, p, dof) == (pytest.approx(s_ref), pytest.approx(p_ref), 3)


def test_sparse_words_are_pooled_before_the_test():
    # Words 3 and 4 have expected counts below five in the smaller sample: pooled into one column.
    a, b = np.array([40, 35, 50, 2, 1]), np.array([80, 60, 95, 3, 4])
    stat, p, dof = pu.chi2_homogeneity(a, b)
    s_ref, p_ref = direct_chi2([40, 35, 50, 3], [80, 60, 95, 7])
    assert (stat, p, dof) == (pytest.approx(s_ref), pytest.approx(p_ref), 3)


def test_merge_or_new_model_follows_the_decision_at_alpha():
    model = pu.TerrainModel(np.array([50.0, 50.0, 50.0]), np.zeros(3))
    same, other = np.array([20.0, 22.0, 18.0]), np.array([50.0, 5.0, 5.0])
    for counts in (same, other):
        k, pvals = assign([model], counts, 0.05)
        assert (k == 0) == (direct_chi2(counts, model.positive)[1] >= 0.05)
    assert assign([model], same, 0.05)[0] == 0 and assign([model], other, 0.05)[0] is None


def _map(rng, probs, n_pos=60, n_unl=200, width=4):
    # Positive words in exact proportion to ``probs`` (the test is about the decision, not
    # about sampling luck), shuffled over the cells; unlabelled words uniform.
    v = len(probs)
    pos = np.repeat(np.arange(v), np.round(np.asarray(probs) * n_pos * width).astype(int))
    pos = rng.permutation(np.resize(pos, n_pos * width)).reshape(n_pos, width)
    unl = rng.choice(v, size=(n_unl, width))
    return np.vstack([pos, unl]), np.r_[np.ones(n_pos, bool), np.zeros(n_unl, bool)]


def test_sequential_fit_creates_a_model_per_terrain_and_partial_fit_agrees():
    rng = np.random.default_rng(0)
    street = np.array([0.5, 0.3, 0.2, 0, 0, 0])
    grass = np.array([0, 0, 0, 0.2, 0.3, 0.5])
    maps = [_map(rng, street), _map(rng, street, n_pos=80), _map(rng, grass), _map(rng, street, n_pos=50)]
    words = np.vstack([w for w, _ in maps])
    labelled = np.concatenate([y for _, y in maps])
    group = np.repeat(np.arange(4), [len(y) for _, y in maps])
    for cls in (pu.PositiveNaiveBayes, pu.ElkanNoto):
        m = cls(n_words=6).fit(words, labelled, local_map=group)
        assert m.assignments_ == [0, 0, 1, 0] and m.n_models_ == 2
        seq = cls(n_words=6)
        for w, y in maps:
            seq.partial_fit(w, y)
        assert seq.assignments_ == m.assignments_
        np.testing.assert_allclose(seq.predict_proba(words), m.predict_proba(words))
        one = cls(n_words=6, terrain_models=False).fit(words, labelled, local_map=group)
        assert one.n_models_ == 1


def test_one_vs_all_takes_the_best_model():
    rng = np.random.default_rng(1)
    street, grass = np.array([0.6, 0.4, 0, 0]), np.array([0, 0, 0.5, 0.5])
    (w1, y1), (w2, y2) = _map(rng, street, n_pos=80, n_unl=40), _map(rng, grass, n_pos=10, n_unl=300)
    m = pu.PositiveNaiveBayes(n_words=4).fit(np.vstack([w1, w2]), np.r_[y1, y2], local_map=np.r_[0 * y1, 0 * y2 + 1])
    assert m.n_models_ == 2
    per_model = []
    for k in range(2):
        p, n = m.class_conditionals(k)
        lr = np.log(p[[2, 3]]).sum() - np.log(n[[2, 3]]).sum()
        per_model.append(1 / (1 + np.exp(-lr)))
    assert m.predict_proba([[2, 3]])[0] == pytest.approx(max(per_model))
    pos = pu.ElkanNoto(n_words=4).fit(np.vstack([w1, w2]), np.r_[y1, y2], local_map=np.r_[0 * y1, 0 * y2 + 1])
    c = pos.c_
    featurewise = np.max([np.minimum(pos.label_proba(k) / c[k], 1 - pos.eps) for k in range(2)], axis=0)
    np.testing.assert_allclose(pos.trav_proba_words(), featurewise)
