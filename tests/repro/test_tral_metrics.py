import numpy as np
import pytest

from convexterrain import DataError
from convexterrain.metrics import error_ratio, per_run_scores, rmse


def test_rmse_by_hand():
    assert rmse([1.0, 2.0, 3.0], [1.0, 2.0, 5.0]) == pytest.approx(np.sqrt(4.0 / 3.0))
    assert rmse(np.array([[0.5], [0.5]]), [0.5, 0.5]) == 0.0


def test_error_ratio_by_hand():
    # |dev| / |y| = 0.5/1, 0/2, 1/4 -> mean 0.25
    assert error_ratio([1.0, 2.0, -4.0], [1.5, 2.0, -3.0]) == pytest.approx(0.25)
    # the floor replaces |y| = 0: 0.1 / 0.01 = 10, 0.1 / 0.1 = 1 -> 5.5
    assert error_ratio([0.0, 0.1], [0.1, 0.2], floor=0.01) == pytest.approx(5.5)


def test_per_run_scores_by_hand():
    y = [1.0, 1.0, 2.0, 2.0]
    p = [1.1, 0.9, 2.0, 3.0]
    s = per_run_scores(y, p, [7, 7, 3, 3])
    assert set(s) == {3, 7}
    assert s[7] == pytest.approx((0.1, 0.1))
    assert s[3] == pytest.approx((np.sqrt(0.5), 0.25))


def test_bad_input():
    with pytest.raises(DataError, match="y_pred has 2"):
        rmse([1.0, 2.0, 3.0], [1.0, 2.0])
    with pytest.raises(DataError, match="NaN"):
        error_ratio([1.0, np.nan], [1.0, 1.0])
    with pytest.raises(DataError, match="floor"):
        error_ratio([1.0], [1.0], floor=0.0)
    with pytest.raises(DataError, match="run_ids"):
        per_run_scores([1.0, 2.0], [1.0, 2.0], [0.5, 1.5])
