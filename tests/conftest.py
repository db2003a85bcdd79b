"""Shared fixtures: small generated TRAL instances."""

from __future__ import annotations

import numpy as np
import pytest

from convexterrain.data.synthetic import make_tral_instance


@pytest.fixture
def small():
    """n=120, 4 modalities (2 informative), c=3, r=2, raw (uncentred) arrays."""
    ds = make_tral_instance(n=120, modality_sizes=(4, 3, 5, 2), n_classes=3, n_controls=2, seed=1)
    return ds.X, ds.Y, ds.Z, ds.modality_sizes


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
