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

Gridding is one ``np.bincount`` per moment (count, Σx, …, Σz²) and one batched 3 × 3
``eigh``; coordinates are taken relative to the cell centre (and z to the cloud's mean)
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
    fx = (pts[:, 0] - c.grid_x[0]) / c.grid_cell
    fy = (pts[:, 1] - c.grid_y[0]) / c.grid_cell
    inside = (fx >= 0) & (fx < nx) & (fy >= 0) & (fy < ny)
    fx, fy, z = fx[inside], fy[inside], pts[inside, 2]
    ix, iy = fx.astype(np.int64), fy.astype(np.int64)
    cell = ix * ny + iy
    ncell = nx * ny
    # Local coordinates: offset from the cell centre, z from the mean of the cloud.
    lx = (fx - ix - 0.5) * c.grid_cell
    ly = (fy - iy - 0.5) * c.grid_cell
    zref = float(z.mean()) if z.size else 0.0
    lz = z - zref

    def csum(w: np.ndarray | None = None) -> np.ndarray:
        return np.bincount(cell, weights=w, minlength=ncell).astype(np.float64)

    count = np.bincount(cell, minlength=ncell)
    valid = count >= c.min_points
    nv = int(valid.sum())
    if nv == 0:
        raise DataError(f"no elevation-map cell has at least min_points = {c.min_points} points "
                        f"({cell.size} of {pts.shape[0]} points fall in the grid x in {c.grid_x}, y in {c.grid_y}, "
                        f"cells of {c.grid_cell} m)")
    n = count[valid].astype(np.float64)
    first = [csum(v)[valid] / n for v in (lx, ly, lz)]
    second = {k: csum(a * b)[valid] / n for k, (a, b) in
              {"xx": (lx, lx), "yy": (ly, ly), "zz": (lz, lz), "xy": (lx, ly), "xz": (lx, lz), "yz": (ly, lz)}.items()}
    mx, my, mz = first
    cov = np.empty((nv, 3, 3))
    cov[:, 0, 0] = second["xx"] - mx * mx
    cov[:, 1, 1] = second["yy"] - my * my
    cov[:, 2, 2] = second["zz"] - mz * mz
    cov[:, 0, 1] = cov[:, 1, 0] = second["xy"] - mx * my
    cov[:, 0, 2] = cov[:, 2, 0] = second["xz"] - mx * mz
    cov[:, 1, 2] = cov[:, 2, 1] = second["yz"] - my * mz
    evals, evecs = np.linalg.eigh(cov)
    normal = evecs[:, :, 0]
    normal = normal * np.where(normal[:, 2:3] < 0, -1.0, 1.0)

    def grid(vals: np.ndarray, k: int | None = None) -> np.ndarray:
        shape = (ncell,) if k is None else (ncell, k)
        full = np.full(shape, np.nan)
        full[valid] = vals
        return full.reshape((nx, ny) if k is None else (nx, ny, k))

    return ElevationMap(
        count=count.reshape(nx, ny),
        elevation=grid(mz + zref),
        variance=grid(np.maximum(cov[:, 2, 2], 0.0)),
        roughness=grid(np.maximum(evals[:, 0], 0.0)),
        normal=grid(normal, 3),
        slope=grid(np.arccos(np.clip(normal[:, 2], 0.0, 1.0))),
        valid=valid.reshape(nx, ny),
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
