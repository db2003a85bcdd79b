"""Simulated drives turned into local maps of words with ground truth (PU paper Sec. III–V).

This is where the lidar simulator (:mod:`convexterrain.sim`) meets the cell features
(:mod:`convexterrain.features.lidar_cells`): a recorded track's ``d_P`` windows are cut into
local maps of ``d_M`` metres, each window's points give one feature vector per cell with at
least five points, and every ablation's vocabulary turns them into words. The ground truth
of a cell is the robot's physical traversability from the scene
(:func:`convexterrain.sim.lidar_robot.traversable_cells`), used only for evaluation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..features.lidar_cells import ABLATIONS, LocalMap, Vocabulary, build_local_map, lidar_cell_features
from ..sim.lidar_robot import traversable_cells
from ..sim.lidar_track import LidarTrack


@dataclass
class TrackMaps:
    """The local maps of one track: ``maps[ablation][k]`` and ``truth[k]`` (n_cells,) bool."""

    name: str
    maps: dict[str, list[LocalMap]]
    truth: list[np.ndarray]


def truth_of(grid: np.ndarray, ij: np.ndarray) -> np.ndarray:
    """Ground-truth traversability of cells ``ij`` in ``grid`` (cells outside it: not traversable)."""
    ok = (ij[:, 0] >= 0) & (ij[:, 0] < grid.shape[0]) & (ij[:, 1] >= 0) & (ij[:, 1] < grid.shape[1])
    out = np.zeros(len(ij), dtype=bool)
    out[ok] = grid[ij[ok, 0], ij[ok, 1]]
    return out


def track_maps(track: LidarTrack, name: str, vocabulary: Vocabulary, d_M: float = 20.0,
               min_points: int = 5) -> TrackMaps:
    """Cut ``track`` into local maps of ``d_M`` metres and build each ablation's words."""
    per_map = max(1, int(round(d_M / track.d_P)))
    feats = [lidar_cell_features(p, r, track.cell, min_points) if len(p) >= min_points
             else (np.zeros((0, 2), dtype=np.int64), np.zeros((0, 5)))
             for p, r in zip(track.points, track.remission)]
    maps: dict[str, list[LocalMap]] = {a: [] for a in ABLATIONS}
    truth = []
    grid = traversable_cells(track.scene, track.robot, track.cell)
    for k0 in range(0, len(feats), per_map):
        win = feats[k0: k0 + per_map]
        fp = np.concatenate(track.footprint[k0: k0 + per_map])
        for a, names in ABLATIONS.items():
            maps[a].append(build_local_map(win, fp, vocabulary.select(names)))
        truth.append(truth_of(grid, maps["Full"][-1].ij))
    return TrackMaps(name, maps, truth)


def stack_maps(maps: list[LocalMap]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Words (padded to one width), labelled flags and local-map index of the cells of ``maps``."""
    width = max(m.words.shape[1] for m in maps)
    words = np.concatenate([np.pad(m.words, ((0, 0), (0, width - m.words.shape[1])), constant_values=-1)
                            for m in maps])
    labelled = np.concatenate([m.labelled for m in maps])
    group = np.concatenate([np.full(len(m.ij), k) for k, m in enumerate(maps)])
    return words, labelled, group
