"""PNB and POS against hand-computed values on a tiny vocabulary (PU paper Sec. IV-B, IV-C)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.base import clone

from convexterrain import DataError
from convexterrain.baselines import pu

# |V| = 3. Positive cells: [0, 0], [0, 1]; unlabelled: [1, 2], [2, 2, 2], [0].
# C(f, PD) = (3, 1, 0), C(PD) = 4; C(f, UD) = (1, 1, 4), C(UD) = 6.
WORDS = np.array([[0, 0, -1], [0, 1, -1], [1, 2, -1], [2, 2, 2], [0, -1, -1]])
LABELLED = np.array([True, True, False, False, False])


def logit(p):
    return np.log(p / (1 - p))


def test_pnb_class_conditionals_by_hand():
    m = pu.PositiveNaiveBayes(prior=0.5, n_words=3).fit(WORDS, LABELLED)
    p_pos, p_neg = m.class_conditionals()
    # alpha_p = 1/3: (1/3 + C(f, PD)) / (1 + 4).
    np.testing.assert_allclose(p_pos, [2 / 3, 4 / 15, 1 / 15])
    # C_N = max(C(f, UD) - P(f|trav) * 0.5 * 6, 0) = (0, 0.2, 3.8); eta = 0.5 * 6 / 4 = 0.75;
    # P(f | not trav) = (1 + C_N eta) / (3 + 3).
    np.testing.assert_allclose(p_neg, [1 / 6, 1.15 / 6, 3.85 / 6])
    assert p_neg.sum() == pytest.approx(1.0)


def test_pnb_posterior_by_hand():
    m = pu.PositiveNaiveBayes(prior=0.5, n_words=3).fit(WORDS, LABELLED)
    pos = [2 / 3, 4 / 15, 1 / 15]
    neg = [1 / 6, 1.15 / 6, 3.85 / 6]
    expected = []
    for row in WORDS:
        a = 0.5 * np.prod([pos[f] for f in row if f >= 0])
        b = 0.5 * np.prod([neg[f] for f in row if f >= 0])
        expected.append(a / (a + b))
    np.testing.assert_allclose(m.predict_proba(WORDS), expected)
    # Another prior enters as P(trav) in C_N and in Bayes' rule.
    m3 = pu.PositiveNaiveBayes(prior=0.3, n_words=3).fit(WORDS, LABELLED)
    c_n = np.maximum(np.array([1, 1, 4]) - np.array(pos) * 0.3 * 6, 0)
    eta = 0.7 * 6 / c_n.sum()
    neg3 = (1 + c_n * eta) / (3 + 0.7 * 6)
    a, b = 0.3 * pos[0] * pos[1], 0.7 * neg3[0] * neg3[1]
    assert m3.predict_proba([[0, 1]])[0] == pytest.approx(a / (a + b))


def test_pos_by_hand():
    m = pu.ElkanNoto(prior=0.5, eps=1e-3, n_words=3).fit(WORDS, LABELLED)
    # P(label) = 4/10; P(f|label) = (2/3, 4/15, 1/15); P(f|unl) = (1 + C(f,UD)) / (3 + 6) = (2/9, 2/9, 5/9).
    np.testing.assert_allclose(m.label_proba(), [2 / 3, 4 / 9, 2 / 27])
    assert m.c_ == [pytest.approx(2 / 3)]  # the maximum of g over the observed words
    np.testing.assert_allclose(m.trav_proba_words(), [1 - 1e-3, 2 / 3, 1 / 9])  # min(g / c, 1 - eps)
    got = m.predict_proba([[1, 2, -1], [0, 1, -1], [2, 2, 2]])
    np.testing.assert_allclose(logit(got), [np.log(2) + np.log(1 / 8), logit(0.999) + np.log(2), 3 * np.log(1 / 8)])


def test_pos_log_odds_fusion_subtracts_the_prior():
    # With prior 0.2 the fused log-odds is sum_i logodds(trav | f_i) - (n - 1) logodds(0.2).
    m = pu.ElkanNoto(prior=0.2, n_words=3).fit(WORDS, LABELLED)
    p = m.trav_proba_words()
    got = logit(m.predict_proba([[1, 2, 2]])[0])
    assert got == pytest.approx(logit(p[1]) + 2 * logit(p[2]) - 2 * logit(0.2))
    assert m.predict_proba([[-1, -1, -1]])[0] == pytest.approx(0.2)  # no words: the prior


def test_never_seen_words_are_not_traversable():
    # |V| = 50; a lot of unlabelled data, as in a real local map (C(PD) << (1 - pi) C(UD)).
    words = np.array([[0, 0], [0, 1]] + [[2, 3]] * 100)
    labelled = np.arange(len(words)) < 2
    unseen = [[7, 8]]
    for cls in (pu.PositiveNaiveBayes, pu.ElkanNoto):
        assert cls(n_words=50).fit(words, labelled).predict_proba(unseen)[0] < 0.5
    # The paper's reason for alpha_p != alpha_n: with alpha_p = alpha_n = 1 the unseen cell is traversable.
    assert pu.PositiveNaiveBayes(n_words=50, alpha_p=1.0).fit(words, labelled).predict_proba(unseen)[0] > 0.5


def test_out_of_vocabulary_and_bad_input_are_clear_errors():
    m = pu.PositiveNaiveBayes(n_words=3).fit(WORDS, LABELLED)
    with pytest.raises(DataError, match="outside the vocabulary of size"):
        m.predict_proba([[0, 3]])
    with pytest.raises(DataError, match="outside the vocabulary"):
        pu.ElkanNoto(n_words=2).fit(WORDS, LABELLED)
    with pytest.raises(DataError, match="integers"):
        m.predict_proba([[0.5, 1.0]])
    with pytest.raises(DataError, match=">= 0, or -1"):
        m.predict_proba([[0, -2]])
    with pytest.raises(DataError, match="labelled must have shape"):
        pu.PositiveNaiveBayes().fit(WORDS, LABELLED[:3])
    with pytest.raises(DataError, match="prior"):
        pu.PositiveNaiveBayes(prior=1.0).fit(WORDS, LABELLED)
    with pytest.raises(DataError, match="not fitted"):
        pu.ElkanNoto().predict_proba(WORDS)


def test_sklearn_conventions():
    m = pu.PositiveNaiveBayes(prior=0.4).fit(WORDS, LABELLED)
    assert clone(m).get_params()["prior"] == 0.4 and not hasattr(clone(m), "models_")
    assert m.n_words_ == 3  # inferred from the words seen in fit
    np.testing.assert_array_equal(m.predict(WORDS), m.predict_proba(WORDS) > 0.5)


@settings(deadline=None, max_examples=30)
@given(st.lists(st.lists(st.integers(-1, 5), min_size=1, max_size=4), min_size=3, max_size=12), st.data())
def test_probabilities_are_valid_and_padding_is_neutral(rows, data):
    width = max(len(r) for r in rows)
    words = np.array([r + [-1] * (width - len(r)) for r in rows])
    labelled = np.array(data.draw(st.lists(st.booleans(), min_size=len(rows), max_size=len(rows))))
    for cls in (pu.PositiveNaiveBayes, pu.ElkanNoto):
        if not np.any(words[labelled] >= 0):
            with pytest.raises(DataError, match="no labelled cell has a word"):
                cls(n_words=6).fit(words, labelled)
            continue
        m = cls(n_words=6).fit(words, labelled)
        p = m.predict_proba(words)
        assert np.all((p >= 0) & (p <= 1))
        padded = np.hstack([words, -np.ones((len(rows), 2), dtype=int)])
        np.testing.assert_allclose(m.predict_proba(padded), p)
