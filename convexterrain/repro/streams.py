"""Random streams of the reproductions: one ``SeedSequence`` per world, scene, rover or track.

A reproduction seeds every random thing it simulates from its base seed and a key naming
that thing (test, repetition or run, role). ``SeedSequence`` hashes the whole key, so two
different keys or base seeds never give the same stream. Integer arithmetic on the base
seed did: in the RTILE reproduction ``seed + 7·rep + 3`` (Test 4's prior rover) equalled
``seed + 3`` (Test 3's world), and ``seed + 7·rep`` made seed 0's repetition 1 seed 7's
repetition 0; in the PU reproduction base seed 0's campus scene and its first track both
drew ``default_rng(0)`` (docs/reliability.md, tests/reliability/test_determinism.py).
"""

from __future__ import annotations

import numpy as np

from ..errors import DataError


def stream(seed: int, *key: int) -> np.random.SeedSequence:
    """The seed of the stream named ``key`` under base ``seed`` (accepted by ``np.random.default_rng``).

    ``SeedSequence`` ignores trailing zeros (``[s, 2, 0]`` is ``[s, 2]``), so the keys of one
    reproduction all have the same length, or end in a non-zero role number.
    """
    if isinstance(seed, bool) or not (isinstance(seed, int | np.integer) and seed >= 0):
        raise DataError(f"seed must be a non-negative integer, got {seed!r}")
    return np.random.SeedSequence([int(seed), *key])
