"""Intercept treatments of Eq. (4), and when each has a minimiser (docs/mathematics.md §2, §9, §10).

Eq. (4) has no bias term. Two treatments are implemented, as data transformations, so that
every solver and every certificate sees an ordinary Eq. (4) problem:

``"bias"`` (the default of :class:`~convexterrain.estimators.TRAL`)
    A constant feature 1 is appended to X as its own one-feature modality; Z stays one-hot
    and Y stays raw. Its row b of V is the intercept of the terrain scores, ẑ = Vᵀx + b, and
    the controls inherit it through U, ŷ = Uᵀẑ (the paper's model: controls are a linear
    function of the terrain representation). The intercept block is penalised like every
    other block, by λ1 Σ_i |b_i| + λ2 ‖bᵀU‖ (a feature of value 1 against losses summed over n
    samples). On this data F has a minimiser whenever some
    point has F < L_∞ (docs/mathematics.md §10, :func:`~convexterrain.tral.existence.existence_certificate`).
``"centre"``
    X, Z and Y are centred with their training means (the earlier default). The columns of a
    centred Z sum to zero, so σ_c(QᵀZ) = 0, L_∞ = inf of the losses, and F has in general no
    minimiser: it decreases while ‖U‖ grows without bound (§9). Kept for comparison.

Centring X only, or fitting free intercepts separately in the two losses, both reduce to
the centred problem plus constants (§10), so they are not offered.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

INTERCEPT_MODES = ("bias", "centre", "none")
BIAS_NAME = "intercept"


def with_bias(X: np.ndarray, modality_sizes: Sequence[int]) -> tuple[np.ndarray, tuple[int, ...]]:
    """``[X, 1]`` and the modality sizes with the one-feature intercept modality appended."""
    X = np.asarray(X, dtype=float)
    return np.hstack([X, np.ones((X.shape[0], 1))]), (*(int(s) for s in modality_sizes), 1)


def centred(*arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    """Each array minus its column means (the ``"centre"`` treatment)."""
    return tuple(np.asarray(a, dtype=float) - np.asarray(a, dtype=float).mean(axis=0) for a in arrays)


def intercept_data(
    X: np.ndarray, Y: np.ndarray, Z: np.ndarray, modality_sizes: Sequence[int], mode: str = "bias"
) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[int, ...]]:
    """The arrays (X, Y, Z, modality sizes) on which Eq. (4) is solved under an intercept treatment."""
    if mode not in INTERCEPT_MODES:
        raise ValueError(f"intercept must be one of {', '.join(INTERCEPT_MODES)}, got {mode!r}")
    sizes = tuple(int(s) for s in modality_sizes)
    if mode == "bias":
        Xb, sizes = with_bias(X, sizes)
        return Xb, np.asarray(Y, dtype=float), np.asarray(Z, dtype=float), sizes
    if mode == "centre":
        Xc, Yc, Zc = centred(X, Y, Z)
        return Xc, Yc, Zc, sizes
    return np.asarray(X, dtype=float), np.asarray(Y, dtype=float), np.asarray(Z, dtype=float), sizes
