"""Lidar grid-cell features, their vocabulary and local maps (PU paper Sec. III and IV-A).

Per cell of a 2-D grid of side ``r`` with at least five points (fewer: the cell is skipped,
so that the covariance and its eigenvectors are well defined) the feature vector is

1. ``max_dz``: the maximum absolute difference of the z coordinates,
2. ``remission_mean`` and 3. ``remission_variance`` of the points' remissions,
4. ``roughness``: the smallest eigenvalue of the point covariance,
5. ``slope``: the angle between its eigenvector (the normal) and gravity.

Every ``d_P`` metres travelled one feature vector is computed per cell from the points seen
over those ``d_P`` metres and added to the cell; the cells of ``d_M`` metres of travel form a
local map (the paper: d_P = 0.5 m, d_M = 20 m). A feature vector is discretised by fixed
increments per dimension into one word of a vocabulary :class:`Vocabulary`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import as_float_matrix
from ..errors import DataError
from .geometry import cell_statistics

#: The five measures of Sec. IV-A, in this column order.
PU_FEATURES: tuple[str, ...] = ("max_dz", "remission_mean", "remission_variance", "roughness", "slope")
#: The paper's ablations (Sec. V): no remission values, no roughness and slope values.
ABLATIONS: dict[str, tuple[str, ...]] = {
    "Full": PU_FEATURES,
    "NoRe": ("max_dz", "roughness", "slope"),
    "NoRS": ("max_dz", "remission_mean", "remission_variance"),
}


def lidar_cell_features(points: object, remission: object, cell: float = 0.5, min_points: int = 5,
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Feature vectors of the grid cells of one point cloud (PU paper Sec. IV-A).

    Parameters
    ----------
    points : array_like (N, 3)
        Registered points, world frame (z up), metres.
    remission : array_like (N,)
        Calibrated remission of each point.
    cell : float
        Grid resolution r (m); the grid is aligned with the world origin, so cell ``(i, j)``
        is the same square in every call.
    min_points : int
        Cells with fewer points are skipped (the paper: five).

    Returns
    -------
    ij : ndarray of int (k, 2)
        World grid indices of the cells with ``min_points`` points or more.
    features : ndarray (k, 5)
        Columns :data:`PU_FEATURES`; slope in radians, roughness in m².

    Raises
    ------
    DataError
        Bad shapes, NaN/Inf, mismatched lengths, a non-positive cell size.
    """
    pts = as_float_matrix(points, "points")
    if pts.shape[1] != 3:
        raise DataError(f"points must have shape (N, 3) (x, y, z), got {pts.shape}")
    rem = as_float_matrix(remission, "remission", ndim=1)
    if rem.shape[0] != pts.shape[0]:
        raise DataError(f"remission has {rem.shape[0]} values for {pts.shape[0]} points")
    if not (np.isfinite(cell) and cell > 0) or int(min_points) < 1:
        raise DataError(f"cell must be a positive length and min_points >= 1, got {cell}, {min_points}")
    lo = np.floor(pts[:, :2].min(axis=0) / cell).astype(np.int64)
    hi = np.floor(pts[:, :2].max(axis=0) / cell).astype(np.int64)
    shape = (int(hi[0] - lo[0] + 1), int(hi[1] - lo[1] + 1))
    st = cell_statistics(pts, (lo[0] * cell, lo[1] * cell), cell, shape, int(min_points), values=rem)
    ij = np.column_stack([st.cells // shape[1] + lo[0], st.cells % shape[1] + lo[1]])
    feats = np.column_stack([st.z_range, st.value_mean, st.value_variance, st.roughness, st.slope])
    return ij, feats


@dataclass(frozen=True)
class Vocabulary:
    """Discretisation of feature vectors by fixed increments into words (PU paper Sec. III).

    Dimension ``k`` of a vector falls in bin ``floor(x_k / increment_k)``, clipped to
    ``[0, n_bins_k − 1]`` (values beyond the last increment share the last bin); the word is
    the bin tuple's index in row-major order, so ``size = Π n_bins``.

    The default increments were set from the physical ranges before any classifier was run
    and are the same for both robots (the paper: "the same parameters to discretize the
    feature vectors for both robots"): height range 5 cm up to 45 cm and more, remission
    0.1, its variance 0.002 (a standard deviation of 0.045 for the first step), roughness
    0.001 m² (a 3 cm spread), slope 10° up to 50° and more.
    """

    names: tuple[str, ...] = PU_FEATURES
    increments: tuple[float, ...] = (0.05, 0.1, 0.002, 0.001, np.radians(10.0))
    n_bins: tuple[int, ...] = (10, 10, 6, 8, 6)

    def __post_init__(self) -> None:
        if not (len(self.names) == len(self.increments) == len(self.n_bins)) or not self.names:
            raise DataError(f"Vocabulary needs one increment and one bin count per feature, got {len(self.names)} "
                            f"names, {len(self.increments)} increments, {len(self.n_bins)} bin counts")
        if any(not (np.isfinite(i) and i > 0) for i in self.increments) or any(int(b) < 1 for b in self.n_bins):
            raise DataError(f"increments must be positive and n_bins >= 1, got {self.increments}, {self.n_bins}")

    @property
    def size(self) -> int:
        """|V|, the number of words."""
        return int(np.prod(self.n_bins))

    def select(self, names: tuple[str, ...]) -> Vocabulary:
        """The vocabulary of a subset of the features (an ablation), same increments."""
        missing = [n for n in names if n not in self.names]
        if missing:
            raise DataError(f"features {missing} are not in the vocabulary {self.names}")
        k = [self.names.index(n) for n in names]
        return Vocabulary(tuple(names), tuple(self.increments[i] for i in k), tuple(self.n_bins[i] for i in k))

    def words(self, features: np.ndarray, names: tuple[str, ...] = PU_FEATURES) -> np.ndarray:
        """Words (k,) of feature vectors (k, len(names)) whose columns are ``names``."""
        f = as_float_matrix(features, "features")
        if f.shape[1] != len(names):
            raise DataError(f"features have {f.shape[1]} columns for the {len(names)} names {names}")
        cols = [names.index(n) for n in self.names]
        bins = np.floor(f[:, cols] / np.asarray(self.increments)).astype(np.int64)
        bins = np.clip(bins, 0, np.asarray(self.n_bins) - 1)
        return np.ravel_multi_index(tuple(bins.T), self.n_bins)


@dataclass(frozen=True)
class LocalMap:
    """The cells of ``d_M`` metres of travel and their observed words (PU paper Sec. III).

    Attributes
    ----------
    ij : ndarray of int (n_cells, 2)
        World grid indices, sorted.
    words : ndarray of int (n_cells, n_obs)
        The words of each cell, one per ``d_P`` window that saw it, −1 padding.
    labelled : ndarray of bool (n_cells,)
        Cells under the robot's footprint during the map's drive (the positive labels).
    """

    ij: np.ndarray
    words: np.ndarray
    labelled: np.ndarray


def build_local_map(window_features: list[tuple[np.ndarray, np.ndarray]], footprint: np.ndarray,
                    vocabulary: Vocabulary, names: tuple[str, ...] = PU_FEATURES) -> LocalMap:
    """One local map from the ``(ij, features)`` of its ``d_P`` windows and its footprint cells.

    ``window_features[k]`` is :func:`lidar_cell_features` of window ``k``'s points (columns
    ``names``); each window adds one word to each cell it has a feature vector for.
    """
    parts = [(ij, vocabulary.words(f, names), np.full(len(ij), k))
             for k, (ij, f) in enumerate(window_features) if len(ij)]
    if not parts:
        raise DataError("no cell of the local map has enough points for a feature vector")
    ij, words, win = (np.concatenate(a) for a in zip(*parts))
    cells, inv = np.unique(ij, axis=0, return_inverse=True)
    inv = inv.ravel()
    order = np.lexsort((win, inv))
    inv, words = inv[order], words[order]
    counts = np.bincount(inv, minlength=len(cells))
    pos = np.arange(inv.size) - np.repeat(np.cumsum(counts) - counts, counts)
    table = np.full((len(cells), int(counts.max())), -1, dtype=np.int64)
    table[inv, pos] = words
    fp = np.asarray(footprint, dtype=np.int64).reshape(-1, 2)
    key = cells[:, 0] * (1 << 32) + cells[:, 1]
    labelled = np.isin(key, fp[:, 0] * (1 << 32) + fp[:, 1])
    return LocalMap(cells, table, labelled)
