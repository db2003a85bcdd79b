"""Grid elevation map of a point cloud and its elevation / normal / variance features.

TRAL paper Sec. V-B: "the point cloud data ... is used to compute Elevation Maps based on
grids to discretely represent the grid-wise elevation and variance of the unstructured
terrain ... Normal vector maps and variance maps are also calculated". Per cell we follow
the PU lidar paper (Sec. IV-A): the covariance of the points in a cell gives the normal
(eigenvector of the smallest eigenvalue, oriented upwards), the slope (angle between the
normal and gravity) and the roughness (the smallest eigenvalue), and cells with fewer than
five points (``min_points``) are ignored so that these are well defined.

Empty cells are left out of every summary: statistics are over non-empty cells only, a
pooled region without a non-empty cell takes the mean over all non-empty cells (a neutral
value rather than a fake 0 m), and the ``elevation`` block reports the fraction of
non-empty cells. A cloud with no non-empty cell at all raises ``DataError``.

:func:`cell_statistics` is the one gridding of the package: the elevation map here and the
PU lidar cell features (:mod:`.lidar_cells`: height range, remission mean and variance,
roughness, slope per cell) both call it. Gridding is one ``np.bincount`` per moment
(count, Σx, …, Σz²), one batched 3 × 3 ``eigh`` and one sort for the per-cell height
range; coordinates are taken relative to the cell centre (and z to the cloud's mean)
before the moments are summed, which keeps the one-pass covariance accurate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import as_float_matrix
from ..errors import DataError
from .config import FeatureConfig, resolve


@dataclass(frozen=True)
class ElevationMap:
    """Per-cell maps of shape ``(nx, ny)`` (x forward, y left); NaN in empty cells.

    Attributes
    ----------
    count : ndarray of int
        Points per cell (after thinning).
    elevation : ndarray
        Mean z of the cell's points (metres, robot frame).
    variance : ndarray
        Variance of z in the cell (m²).
    roughness : ndarray
        Smallest eigenvalue of the cell's point covariance (m²), PU paper's roughness.
    normal : ndarray of shape (nx, ny, 3)
        Unit normal with non-negative z.
    slope : ndarray
        Angle between normal and vertical, radians.
    valid : ndarray of bool
        ``count >= min_points``.
    """

    count: np.ndarray
    elevation: np.ndarray
    variance: np.ndarray
    roughness: np.ndarray
    normal: np.ndarray
    slope: np.ndarray
    valid: np.ndarray


def geometry_modality_sizes(config: FeatureConfig | None = None) -> dict[str, int]:
    """Length of the ``elevation``, ``normal`` and ``variance`` blocks."""
    c = resolve(config)
    pooled = c.grid_pool[0] * c.grid_pool[1]
    return {"elevation": pooled + 7, "normal": 7 + len(c.slope_bins_deg) - 1, "variance": pooled + 8}


def elevation_map(points: object, config: FeatureConfig | None = None) -> ElevationMap:
    """Grid a point cloud into an elevation map (TRAL ref. [58]; PU paper Sec. IV-A).

    Parameters
    ----------
    points : array_like of shape (N, 3)
        Points in the robot frame (x forward, y left, z up), metres. Points outside
        ``grid_x × grid_y`` are dropped; clouds over ``max_points`` are thinned by a stride.
    config : FeatureConfig, optional

    Raises
    ------
    DataError
        Wrong shape, NaN/Inf, or no cell with at least ``min_points`` points.
    """
    c = resolve(config)
    pts = as_float_matrix(points, "points")
    if pts.shape[1] != 3:
        raise DataError(f"points must have shape (N, 3) (x, y, z), got {pts.shape}")
    if c.max_points is not None and pts.shape[0] > c.max_points:
        pts = pts[:: -(-pts.shape[0] // c.max_points)]  # ceil(N / max_points) stride
    nx, ny = c.grid_shape
    stats = cell_statistics(pts, (c.grid_x[0], c.grid_y[0]), c.grid_cell, (nx, ny), c.min_points)
    if stats.cells.size == 0:
        raise DataError(f"no elevation-map cell has at least min_points = {c.min_points} points "
                        f"({stats.n_inside} of {pts.shape[0]} points fall in the grid x in {c.grid_x}, "
                        f"y in {c.grid_y}, cells of {c.grid_cell} m)")
    valid = np.zeros(nx * ny, dtype=bool)
    valid[stats.cells] = True

    def grid(vals: np.ndarray, k: int | None = None) -> np.ndarray:
        shape = (nx * ny,) if k is None else (nx * ny, k)
        full = np.full(shape, np.nan)
        full[stats.cells] = vals
        return full.reshape((nx, ny) if k is None else (nx, ny, k))

    return ElevationMap(
        count=stats.count_all.reshape(nx, ny),
        elevation=grid(stats.mean[:, 2]),
        variance=grid(stats.z_variance),
        roughness=grid(stats.roughness),
        normal=grid(stats.normal, 3),
        slope=grid(stats.slope),
        valid=valid.reshape(nx, ny),
    )


@dataclass(frozen=True)
class CellStatistics:
    """Per-cell statistics of the points of a grid, for the cells with ``min_points`` or more.

    Attributes
    ----------
    cells : ndarray of int (k,)
        Flat indices (``i · ny + j``) of the kept cells, increasing.
    count_all : ndarray of int (nx · ny,)
        Points per cell, every cell.
    count : ndarray of int (k,)
    mean : ndarray (k, 3)
        Mean point of the cell.
    z_variance : ndarray (k,)
        Variance of z (m²).
    z_range : ndarray (k,)
        Maximum absolute difference of z between two points of the cell (m).
    roughness : ndarray (k,)
        Smallest eigenvalue of the point covariance (m²).
    normal : ndarray (k, 3)
        Its eigenvector, oriented upwards.
    slope : ndarray (k,)
        Angle between the normal and gravity (radians).
    value_mean, value_variance : ndarray (k,) or None
        Mean and variance of the per-point ``values`` (e.g. lidar remission), if given.
    n_inside : int
        Points that fell inside the grid.
    """

    cells: np.ndarray
    count_all: np.ndarray
    count: np.ndarray
    mean: np.ndarray
    z_variance: np.ndarray
    z_range: np.ndarray
    roughness: np.ndarray
    normal: np.ndarray
    slope: np.ndarray
    value_mean: np.ndarray | None
    value_variance: np.ndarray | None
    n_inside: int


def cell_statistics(points: np.ndarray, origin: tuple[float, float], cell: float, shape: tuple[int, int],
                    min_points: int, values: np.ndarray | None = None) -> CellStatistics:
    """Grid ``points`` (N, 3) into ``shape`` cells of side ``cell`` from ``origin`` (PU paper Sec. IV-A).

    The one gridding of the package: the TRAL elevation map and the PU lidar cell features
    both call it. ``points`` must already be validated (finite, (N, 3)); points outside the
    grid are dropped. Cells with fewer than ``min_points`` points are skipped, so that the
    covariance, its eigenvalues and the normal are well defined (the PU paper uses five).
    """
    nx, ny = shape
    fx = (points[:, 0] - origin[0]) / cell
    fy = (points[:, 1] - origin[1]) / cell
    inside = (fx >= 0) & (fx < nx) & (fy >= 0) & (fy < ny)
    fx, fy, z = fx[inside], fy[inside], points[inside, 2]
    ix, iy = fx.astype(np.int64), fy.astype(np.int64)
    cell_of = ix * ny + iy
    ncell = nx * ny
    # Local coordinates: offset from the cell centre, z from the mean of the cloud, which
    # keeps the one-pass moments below accurate far from the origin.
    lx = (fx - ix - 0.5) * cell
    ly = (fy - iy - 0.5) * cell
    zref = float(z.mean()) if z.size else 0.0
    lz = z - zref

    count_all = np.bincount(cell_of, minlength=ncell)
    valid = count_all >= min_points
    cells = np.flatnonzero(valid)
    pick = valid[cell_of]  # points of kept cells
    cell_of, lx, ly, lz = cell_of[pick], lx[pick], ly[pick], lz[pick]

    def csum(w: np.ndarray) -> np.ndarray:
        return np.bincount(cell_of, weights=w, minlength=ncell)[cells]

    n = count_all[cells].astype(np.float64)
    mx, my, mz = (csum(v) / n for v in (lx, ly, lz))
    cov = np.empty((cells.size, 3, 3))
    cov[:, 0, 0] = csum(lx * lx) / n - mx * mx
    cov[:, 1, 1] = csum(ly * ly) / n - my * my
    cov[:, 2, 2] = csum(lz * lz) / n - mz * mz
    cov[:, 0, 1] = cov[:, 1, 0] = csum(lx * ly) / n - mx * my
    cov[:, 0, 2] = cov[:, 2, 0] = csum(lx * lz) / n - mx * mz
    cov[:, 1, 2] = cov[:, 2, 1] = csum(ly * lz) / n - my * mz
    evals, evecs = np.linalg.eigh(cov)
    normal = evecs[:, :, 0]
    normal = normal * np.where(normal[:, 2:3] < 0, -1.0, 1.0)
    # max |z_a - z_b| within a cell = max - min: one sort by cell, then segment reductions.
    order = np.argsort(cell_of, kind="stable")
    starts = np.searchsorted(cell_of[order], cells)
    zs = lz[order]
    z_range = np.maximum.reduceat(zs, starts) - np.minimum.reduceat(zs, starts) if cells.size else np.zeros(0)
    vm = vv = None
    if values is not None:
        val = np.asarray(values, dtype=np.float64)[inside][pick]
        vm = csum(val) / n
        vv = np.maximum(csum((val - vm[np.searchsorted(cells, cell_of)]) ** 2) / n, 0.0)
    centre = np.column_stack([(cells // ny + 0.5) * cell + origin[0], (cells % ny + 0.5) * cell + origin[1]])
    return CellStatistics(
        cells=cells, count_all=count_all, count=count_all[cells],
        mean=np.column_stack([centre[:, 0] + mx, centre[:, 1] + my, mz + zref]),
        z_variance=np.maximum(cov[:, 2, 2], 0.0), z_range=z_range, roughness=np.maximum(evals[:, 0], 0.0),
        normal=normal, slope=np.arccos(np.clip(normal[:, 2], 0.0, 1.0)),
        value_mean=vm, value_variance=vv, n_inside=int(inside.sum()),
    )


def _pool(values: np.ndarray, valid: np.ndarray, pool: tuple[int, int]) -> np.ndarray:
    # Mean over the non-empty cells of each region; regions with none get the global mean.
    nx, ny = values.shape
    px, py = pool
    region = ((np.arange(nx) * px // nx)[:, None] * py + (np.arange(ny) * py // ny)[None, :])[valid]
    v = values[valid]
    s = np.bincount(region, weights=v, minlength=px * py)
    k = np.bincount(region, minlength=px * py)
    out = np.full(px * py, v.mean())
    out[k > 0] = s[k > 0] / k[k > 0]
    return out


def _adjacent_steps(elev: np.ndarray) -> np.ndarray:
    # Absolute elevation differences between 4-adjacent non-empty cells.
    steps = np.concatenate([np.abs(np.diff(elev, axis=0)).ravel(), np.abs(np.diff(elev, axis=1)).ravel()])
    return steps[np.isfinite(steps)]


def summarise(emap: ElevationMap, config: FeatureConfig | None = None) -> list[tuple[str, np.ndarray]]:
    """Fixed-length ``elevation``, ``normal`` and ``variance`` blocks of an elevation map.

    ``elevation``: pooled mean-elevation map (``grid_pool``, x-major), then mean, std, min,
    max of cell elevations, mean and max step between adjacent cells, fraction of
    non-empty cells. ``normal``: mean normal (x, y, z), slope mean, std, median, max
    (radians), histogram of slopes over ``slope_bins_deg`` (fractions of cells).
    ``variance``: mean, median, 90th percentile, max of the per-cell height standard
    deviation, the same four of the square-rooted roughness (metres), then the pooled
    height-standard-deviation map.
    """
    c = resolve(config)
    ok = emap.valid
    e = emap.elevation[ok]
    steps = _adjacent_steps(emap.elevation)
    step_stats = [float(steps.mean()), float(steps.max())] if steps.size else [0.0, 0.0]
    elevation = np.concatenate([_pool(emap.elevation, ok, c.grid_pool),
                                [e.mean(), e.std(), e.min(), e.max(), *step_stats, ok.mean()]])

    slope = emap.slope[ok]
    hist = np.histogram(np.degrees(slope), bins=np.asarray(c.slope_bins_deg))[0] / slope.size
    normal = np.concatenate([emap.normal[ok].mean(axis=0),
                             [slope.mean(), slope.std(), np.median(slope), slope.max()], hist])

    sd = np.sqrt(emap.variance)
    rough = np.sqrt(emap.roughness[ok])
    q = [50, 90]
    variance = np.concatenate([[sd[ok].mean()], np.percentile(sd[ok], q), [sd[ok].max()],
                               [rough.mean()], np.percentile(rough, q), [rough.max()],
                               _pool(sd, ok, c.grid_pool)])
    return [("elevation", elevation), ("normal", normal), ("variance", variance)]


def extract_geometry_features(points: object, config: FeatureConfig | None = None) -> list[tuple[str, np.ndarray]]:
    """Elevation, normal and variance features of a point cloud (TRAL paper Sec. V-B).

    Parameters
    ----------
    points : array_like of shape (N, 3)
        Robot frame: x forward, y left, z up, metres.
    config : FeatureConfig, optional
        Grid extent, cell size, ``min_points`` (PU paper: at least five), pooling grid.

    Returns
    -------
    list of (str, ndarray)
        ``[("elevation", ...), ("normal", ...), ("variance", ...)]``, lengths given by
        :func:`geometry_modality_sizes`; see :func:`summarise` for the contents.

    Raises
    ------
    DataError
        Bad shape, NaN/Inf, or no cell with ``min_points`` points (too few points in the
        grid for any cell).
    """
    c = resolve(config)
    return summarise(elevation_map(points, c), c)
