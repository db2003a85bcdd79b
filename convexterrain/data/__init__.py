"""Terrain datasets: the validated container and its npz IO."""

from .dataset import TerrainDataset, load_dataset

__all__ = ["TerrainDataset", "load_dataset"]
