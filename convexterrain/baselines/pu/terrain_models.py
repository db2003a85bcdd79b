"""Terrain models and their χ² test (PU paper Sec. IV-D and IV-E).

A terrain model ``m`` holds the counts C(f, PD_m) and C(f, UD_m) of its positive and
unlabelled data. The positive words of a new local map are compared with each model's by
Pearson's χ² test of homogeneity (scipy's ``chi2_contingency`` on the 2 × K table of word
counts, no continuity correction); if the test cannot reject that they come from one
distribution at significance ``alpha`` (the paper: 0.05) the map is merged into that model,
otherwise into a new one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.stats import chi2_contingency

#: Cochran's rule: Pearson's χ² approximation needs expected counts of about five or more.
MIN_EXPECTED = 5.0


@dataclass
class TerrainModel:
    """Counts of one terrain model: ``positive[f] = C(f, PD_m)``, ``unlabelled[f] = C(f, UD_m)``."""

    positive: np.ndarray
    unlabelled: np.ndarray

    def merge(self, positive: np.ndarray, unlabelled: np.ndarray) -> None:
        """PD_m ← PD_m ∪ PD_l and UD_m ← UD_m ∪ UD_l (Sec. IV-E)."""
        self.positive = self.positive + positive
        self.unlabelled = self.unlabelled + unlabelled


def chi2_homogeneity(a: np.ndarray, b: np.ndarray) -> tuple[float, float, int]:
    """Pearson's χ² test that word counts ``a`` and ``b`` come from one multinomial.

    Words seen in neither are dropped. The paper does not say how sparse words are handled;
    with a vocabulary of thousands most words have expected counts far below five, where the
    χ² approximation of the statistic fails (it rejects homogeneous samples too often). So
    words whose smaller expected count is below :data:`MIN_EXPECTED` are pooled into one
    column, as is usual for Pearson's test.

    Returns
    -------
    statistic, p_value : float
    dof : int
        Degrees of freedom (columns − 1). With fewer than two columns the test is void:
        statistic 0, p-value 1 (nothing distinguishes the samples).
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    seen = (a + b) > 0
    a, b = a[seen], b[seen]
    na, nb = a.sum(), b.sum()
    if na == 0 or nb == 0:
        return 0.0, 1.0, 0
    total = a + b
    expected_min = total * min(na, nb) / (na + nb)
    sparse = expected_min < MIN_EXPECTED
    if sparse.any():
        a = np.append(a[~sparse], a[sparse].sum())
        b = np.append(b[~sparse], b[sparse].sum())
    if a.size < 2:
        return 0.0, 1.0, 0
    stat, p, dof, _ = chi2_contingency(np.vstack([a, b]), correction=False)
    return float(stat), float(p), int(dof)


def assign(models: list[TerrainModel], positive: np.ndarray, alpha: float) -> tuple[int | None, list[float]]:
    """Index of the model to merge a local map with positive counts ``positive`` into, or None for a new one.

    Among the models the test does not reject (p ≥ ``alpha``), the one with the largest
    p-value (the paper leaves the choice among several open; the best-fitting is taken).
    """
    pvals = [chi2_homogeneity(positive, m.positive)[1] for m in models]
    ok = [k for k, p in enumerate(pvals) if p >= alpha]
    return (max(ok, key=lambda k: pvals[k]) if ok else None), pvals
