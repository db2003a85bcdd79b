"""Class association P(K_l | K_r) from the counts of near-to-far samples (RTILE paper Sec. 2.5)."""

from __future__ import annotations

import numpy as np

from ...errors import DataError


def association_counts(remote_labels, local_labels, n_remote: int, n_local: int) -> np.ndarray:
    """N[K_r, K_l]: how many samples have remote class K_r and local class K_l (0 = unknown).

    Shape (n_remote + 1, n_local + 1).
    """
    r = np.asarray(remote_labels, dtype=int)
    lo = np.asarray(local_labels, dtype=int)
    if r.shape != lo.shape or r.ndim != 1:
        raise DataError(f"remote and local labels must be 1-D of equal length, got {r.shape} and {lo.shape}")
    if r.size and (r.min() < 0 or r.max() > n_remote or lo.min() < 0 or lo.max() > n_local):
        raise DataError("labels outside 0..n_classes")
    counts = np.zeros((n_remote + 1, n_local + 1), dtype=np.int64)
    np.add.at(counts, (r, lo), 1)
    return counts


def conditional(counts: np.ndarray) -> np.ndarray:
    """P(K_l | K_r) = N_{K_l K_r} / N_{K_r} (Sec. 2.5), rows indexed by K_r.

    A remote class without samples (and the unknown remote class 0, which predicts
    nothing) gets all its mass on the unknown local class 0.
    """
    counts = np.asarray(counts, dtype=float)
    n = counts.sum(axis=1, keepdims=True)
    out = np.divide(counts, n, out=np.zeros_like(counts), where=n > 0)
    out[0] = 0.0
    out[(n[:, 0] == 0) | (np.arange(len(out)) == 0), 0] = 1.0
    return out
