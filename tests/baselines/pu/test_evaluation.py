"""Precision, recall, specificity with the 8-neighbour false-positive rule (PU paper Sec. V-A)."""

from __future__ import annotations

import numpy as np
import pytest

from convexterrain import DataError
from convexterrain.metrics import precision_recall_specificity, traversability_counts


def test_eight_neighbour_rule_on_a_hand_made_grid():
    # 1 = classified traversable. Truth: traversable except the cells marked in ``bad``.
    pred = np.array([
        [1, 1, 1, 1, 0],
        [1, 1, 1, 1, 0],
        [1, 1, 1, 1, 0],
        [0, 0, 0, 0, 0],
    ], dtype=bool)
    truth = np.ones_like(pred)
    truth[1, 1] = False  # all 8 neighbours positive: a false positive
    truth[1, 2] = False  # ditto
    truth[0, 3] = False  # on the grid's edge: neighbours outside are not positive -> ignored
    truth[2, 0] = False  # next to the negative row -> ignored
    truth[3, 3] = False  # predicted not traversable: a true negative
    c = traversability_counts(pred, truth)
    assert c == {"tp": 8, "fp": 2, "ignored": 2, "tn": 1, "fn": 7}
    m = precision_recall_specificity(c)
    assert m == {"precision": pytest.approx(8 / 10), "recall": pytest.approx(8 / 15),
                 "specificity": pytest.approx(1 / 3)}


def test_unobserved_neighbours_are_not_positive_and_not_counted():
    pred = np.ones((3, 3), dtype=bool)
    truth = np.ones((3, 3), dtype=bool)
    truth[1, 1] = False
    assert traversability_counts(pred, truth)["fp"] == 1
    observed = np.ones((3, 3), dtype=bool)
    observed[0, 0] = False  # one neighbour was never classified
    c = traversability_counts(pred, truth, observed)
    assert c["fp"] == 0 and c["ignored"] == 1 and c["tp"] == 7


def test_undefined_ratios_and_bad_grids():
    m = precision_recall_specificity({"tp": 0, "fp": 0, "tn": 3, "fn": 2})
    assert np.isnan(m["precision"]) and m["recall"] == 0 and m["specificity"] == 1
    with pytest.raises(DataError, match="one shape"):
        traversability_counts(np.ones((2, 2), bool), np.ones((2, 3), bool))
    with pytest.raises(DataError, match="boolean"):
        traversability_counts(np.ones((2, 2)), np.ones((2, 2), bool))
