"""Experiment protocols shared by ``paper_repro/`` and the command line.

:func:`simulate_dataset` turns simulated terrain runs (:mod:`convexterrain.sim`) into a
:class:`~convexterrain.TerrainDataset` through the feature pipeline
(:mod:`convexterrain.features`); :func:`default_dataset` is its cached default.
"""

from .cache import cache_dir, default_dataset
from .terrain_dataset import CONTROL_NAMES, SIM_VERSION, default_jobs, simulate_dataset

__all__ = ["CONTROL_NAMES", "SIM_VERSION", "cache_dir", "default_dataset", "default_jobs", "simulate_dataset"]
