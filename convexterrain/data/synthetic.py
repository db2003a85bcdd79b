"""Generated TRAL instances: a latent terrain class drives informative modalities and controls.

This is not the terrain simulator (``convexterrain.sim``): it is
a small statistical model for testing solvers and certificates, where which modalities
carry information is known by construction.

Model: each sample has a class k ~ Uniform{0..c−1}. An informative modality j has
features ``x^j = μ_{j,k} + σ ε`` with class means ``μ_{j,k} ~ N(0, I)``; an
uninformative one is ``x^j = σ ε``. Controls are ``y = b_k + X_inf w + τ η`` with class
controls ``b_k`` and a small linear dependence on the informative features.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import DataError
from .dataset import TerrainDataset


def make_tral_instance(
    n: int = 400,
    modality_sizes: Sequence[int] = (8, 8, 8, 8),
    n_classes: int = 3,
    n_controls: int = 2,
    n_informative: int | None = None,
    noise: float = 1.0,
    control_noise: float = 0.1,
    seed: int = 0,
) -> TerrainDataset:
    """A random instance with the first ``n_informative`` modalities informative.

    Parameters
    ----------
    n : samples; modality_sizes : d_1..d_m; n_classes : c; n_controls : r.
    n_informative : how many modalities carry class information (default: half, at least 1).
    noise : feature noise σ; control_noise : control noise τ.
    seed : seed of ``numpy.random.default_rng``.
    """
    sizes = tuple(int(s) for s in modality_sizes)
    if n < n_classes:
        raise DataError(f"n = {n} is smaller than the number of classes {n_classes}")
    if not sizes or min(sizes) < 1:
        raise DataError(f"modality sizes must be positive, got {sizes}")
    m = len(sizes)
    k_inf = max(1, m // 2) if n_informative is None else int(n_informative)
    if not 0 <= k_inf <= m:
        raise DataError(f"n_informative must lie in 0..{m}, got {k_inf}")
    rng = np.random.default_rng(seed)
    labels = np.concatenate([np.arange(n_classes), rng.integers(0, n_classes, n - n_classes)])
    rng.shuffle(labels)
    blocks = []
    for j, dj in enumerate(sizes):
        x = noise * rng.standard_normal((n, dj))
        if j < k_inf:
            x += rng.standard_normal((n_classes, dj))[labels]
        blocks.append(x)
    X = np.hstack(blocks)
    d_inf = sum(sizes[:k_inf])
    w = 0.1 * rng.standard_normal((d_inf, n_controls))
    b = rng.uniform(0.2, 1.5, (n_classes, n_controls))
    Y = b[labels] + X[:, :d_inf] @ w + control_noise * rng.standard_normal((n, n_controls))
    return TerrainDataset(
        X=X,
        Y=Y,
        terrain=labels,
        terrain_names=tuple(f"class{k}" for k in range(n_classes)),
        modalities=tuple((f"m{j}{'_inf' if j < k_inf else ''}", s) for j, s in enumerate(sizes)),
        run_ids=np.arange(n) // max(1, n // 20),
        control_names=tuple(f"control{k}" for k in range(n_controls)),
        meta={"generator": "make_tral_instance", "seed": seed, "n_informative": k_inf, "noise": noise},
    )
