"""Paired comparison of two methods scored on the same test units (runs), with a correction.

For methods A and B scored on the same n test runs (``a_i``, ``b_i``, e.g. per-run RMSE),
everything is computed on the paired differences ``d_i = a_i − b_i``:

* the mean difference ``d̄`` (negative: A has the smaller error);
* a percentile bootstrap interval of ``d̄``: the runs are resampled with replacement
  ``n_boot`` times (seeded), the interval is the (α/2, 1 − α/2) quantiles of the resampled
  means. It treats the runs as exchangeable units;
* the two-sided Wilcoxon signed-rank p-value of "the differences are symmetric about 0"
  (``scipy.stats.wilcoxon``, zero differences dropped as in Wilcoxon's original test, scipy's
  default choice between the exact null distribution and its normal approximation). When every
  difference is zero there is no evidence of any difference: p = 1 by definition (scipy
  cannot rank an empty sample);
* :func:`holm` adjusts a family of p-values for the number of comparisons (Holm's
  step-down method, which controls the family-wise error rate under any dependence
  between the tests — the comparisons here share methods and runs, so they are dependent).

A difference is "supported by the data" at level α when its Holm-adjusted p-value is below
α; the bootstrap interval then says how large it is.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy.stats import wilcoxon

from ._validation import as_float_matrix
from .errors import DataError


@dataclass(frozen=True)
class PairedComparison:
    """Paired statistics of A − B over n test units (module docstring)."""

    n: int
    mean_a: float
    mean_b: float
    mean_difference: float
    ci_low: float
    ci_high: float
    p_value: float
    wins_a: int  # units where A's score is strictly smaller (better, for an error)
    wins_b: int

    def as_dict(self) -> dict:
        return asdict(self)


def paired_comparison(a: object, b: object, *, n_boot: int = 10_000, level: float = 0.95,
                      seed: int = 0) -> PairedComparison:
    """Mean difference, bootstrap interval and Wilcoxon p-value of ``a − b`` (module docstring).

    Parameters
    ----------
    a, b : (n,) scores of the two methods on the same units, in the same order.
    n_boot : bootstrap resamples (at least 100).
    level : coverage of the interval, in (0, 1).
    seed : seed of the bootstrap resampling.

    Raises
    ------
    DataError
        Unequal lengths, fewer than two units, non-finite scores, bad ``n_boot`` or ``level``.
    """
    a = as_float_matrix(a, "a", ndim=1)
    b = as_float_matrix(b, "b", ndim=1)
    if a.shape != b.shape:
        raise DataError(f"a and b must score the same units: {a.size} and {b.size} values")
    if a.size < 2:
        raise DataError(f"a paired comparison needs at least 2 units, got {a.size}")
    if not (isinstance(n_boot, int | np.integer) and n_boot >= 100):
        raise DataError(f"n_boot must be an integer of at least 100, got {n_boot!r}")
    if not 0 < level < 1:
        raise DataError(f"level must be in (0, 1), got {level!r}")
    d = a - b
    rng = np.random.default_rng(seed)
    # Resampled means in chunks: n_boot × n indices at once can be large.
    means = np.concatenate([d[rng.integers(0, d.size, size=(m, d.size))].mean(axis=1)
                            for m in _chunks(int(n_boot), max(1, 2_000_000 // d.size))])
    lo, hi = np.quantile(means, [(1 - level) / 2, (1 + level) / 2])
    if np.all(d == 0):
        p = 1.0  # no nonzero difference to rank: no evidence against equality
    else:
        p = float(wilcoxon(d, zero_method="wilcox", alternative="two-sided").pvalue)
    return PairedComparison(n=int(d.size), mean_a=float(a.mean()), mean_b=float(b.mean()),
                            mean_difference=float(d.mean()), ci_low=float(lo), ci_high=float(hi), p_value=p,
                            wins_a=int(np.sum(d < 0)), wins_b=int(np.sum(d > 0)))


def _chunks(total: int, size: int) -> list[int]:
    return [min(size, total - k) for k in range(0, total, size)]


def holm(p_values: object) -> np.ndarray:
    """Holm's step-down adjusted p-values (family-wise error rate), in the input order.

    Sorted ascending, ``p_(i)`` becomes ``max_{k ≤ i} min(1, (m − k + 1) p_(k))``; a
    hypothesis is rejected at level α when its adjusted value is ≤ α, exactly the
    hypotheses Holm's procedure rejects.
    """
    p = as_float_matrix(p_values, "p_values", ndim=1) if np.size(p_values) else np.zeros(0)
    if np.any((p < 0) | (p > 1)):
        raise DataError("p-values must lie in [0, 1]")
    m = p.size
    order = np.argsort(p, kind="stable")
    adjusted = np.minimum(1.0, (m - np.arange(m)) * p[order])
    adjusted = np.maximum.accumulate(adjusted)
    out = np.empty(m)
    out[order] = adjusted
    return out
