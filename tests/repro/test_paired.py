"""Paired statistics (convexterrain.paired) on hand-made inputs."""

import numpy as np
import pytest
from scipy.stats import wilcoxon

from convexterrain import DataError
from convexterrain.paired import holm, paired_comparison


def test_a_known_difference_is_found():
    rng = np.random.default_rng(0)
    b = rng.uniform(0.1, 0.5, 40)
    a = b + 0.1 + 0.01 * rng.standard_normal(40)  # A is worse by 0.1 on every unit
    c = paired_comparison(a, b, seed=1)
    assert c.mean_difference == pytest.approx(np.mean(a - b))
    assert c.ci_low < 0.1 < c.ci_high and c.ci_low > 0.09 and c.ci_high < 0.11
    assert c.p_value < 1e-6 and c.wins_b == 40 and c.wins_a == 0
    # the same comparison the other way round flips the sign, not the p-value
    r = paired_comparison(b, a, seed=1)
    assert r.mean_difference == pytest.approx(-c.mean_difference) and r.p_value == pytest.approx(c.p_value)


def test_identical_inputs_give_p_one_and_a_zero_interval():
    a = np.array([0.3, 0.1, 0.7, 0.2])
    c = paired_comparison(a, a.copy())
    assert c.p_value == 1.0 and c.mean_difference == 0.0 and c.ci_low == 0.0 and c.ci_high == 0.0
    assert c.wins_a == c.wins_b == 0


def test_symmetric_differences_are_not_significant():
    b = np.linspace(0.1, 1.0, 20)
    a = b + np.tile([0.05, -0.05], 10)  # as often better as worse, by the same amount
    c = paired_comparison(a, b)
    assert c.p_value > 0.5 and c.ci_low < 0 < c.ci_high and abs(c.mean_difference) < 1e-12


def test_p_value_is_scipys_wilcoxon_without_the_zero_differences():
    a = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0])
    b = np.array([1.0, 1.5, 3.5, 3.0, 4.0, 5.2, 6.1])
    assert paired_comparison(a, b).p_value == pytest.approx(wilcoxon(a - b, zero_method="wilcox").pvalue)


def test_bootstrap_is_seeded():
    rng = np.random.default_rng(3)
    a, b = rng.random(15), rng.random(15)
    assert paired_comparison(a, b, seed=4) == paired_comparison(a, b, seed=4)
    assert paired_comparison(a, b, seed=4).ci_low != paired_comparison(a, b, seed=5).ci_low


def test_holm_by_hand():
    # sorted 0.005, 0.01, 0.03, 0.04 -> 4*0.005, 3*0.01, 2*0.03, max(0.06, 1*0.04)
    p = [0.01, 0.04, 0.03, 0.005]
    assert holm(p) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert holm([0.5, 0.9]) == pytest.approx([1.0, 1.0])
    assert holm([]).size == 0


@pytest.mark.parametrize("a, b, match", [
    ([1.0, 2.0], [1.0], "same units"),
    ([1.0], [2.0], "at least 2"),
    ([1.0, np.nan], [1.0, 2.0], "finite|NaN|nan"),
])
def test_bad_input_is_a_data_error(a, b, match):
    with pytest.raises(DataError, match=match):
        paired_comparison(a, b)


def test_bad_p_values_are_a_data_error():
    with pytest.raises(DataError):
        holm([0.2, 1.5])
