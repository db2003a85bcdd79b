"""Terrain datasets: the validated container, its npz IO, results files, and generated instances."""

from .dataset import TerrainDataset, load_dataset
from .results import load_results
from .synthetic import make_tral_instance

__all__ = ["TerrainDataset", "load_dataset", "load_results", "make_tral_instance"]
