"""Small generated TRAL instances for the verification tests."""

from __future__ import annotations

import numpy as np
import pytest

from convexterrain.data.synthetic import make_tral_instance


@pytest.fixture(scope="module")
def inst():
    """n=200, modalities (4, 3, 5, 2), c=3, r=2: X, Y, Z, sizes, a fixed U."""
    ds = make_tral_instance(n=200, modality_sizes=(4, 3, 5, 2), n_classes=3, n_controls=2, seed=3)
    U = np.random.default_rng(7).standard_normal((3, 2))
    return ds.X, ds.Y, ds.Z, ds.modality_sizes, U


@pytest.fixture(scope="module")
def wide():
    """Rank-deficient: n=20 < d=24 (G = XᵀX singular)."""
    ds = make_tral_instance(n=20, modality_sizes=(6, 6, 6, 6), n_classes=3, n_controls=2, seed=5)
    U = np.random.default_rng(8).standard_normal((3, 2))
    return ds.X, ds.Y, ds.Z, ds.modality_sizes, U
