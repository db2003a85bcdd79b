"""Modality groups: which rows of V belong to which feature modality (paper Sec. III-A)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def modality_slices(modality_sizes: Sequence[int]) -> list[slice]:
    """Row slices g_1..g_m of the feature dimension, one per modality, in order."""
    edges = np.concatenate([[0], np.cumsum(np.asarray(modality_sizes, dtype=np.int64))])
    return [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]


def group_index(modality_sizes: Sequence[int]) -> np.ndarray:
    """Integer modality id of each feature (length d), for ``np.add.reduceat``-style sums."""
    return np.repeat(np.arange(len(modality_sizes)), np.asarray(modality_sizes, dtype=np.int64))


def group_sq_norms(M: np.ndarray, modality_sizes: Sequence[int]) -> np.ndarray:
    """Squared norms of each modality block of each column of ``M`` (d × k) → (m × k).

    Uses ``np.add.reduceat`` over row blocks, so there is no Python loop over modalities.
    """
    starts = np.concatenate([[0], np.cumsum(modality_sizes)[:-1]]).astype(np.int64)
    return np.add.reduceat(M * M, starts, axis=0)
