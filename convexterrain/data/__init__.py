"""Terrain datasets: the validated container, its npz IO, and generated instances."""

from .dataset import TerrainDataset, load_dataset
from .synthetic import make_tral_instance

__all__ = ["TerrainDataset", "load_dataset", "make_tral_instance"]
