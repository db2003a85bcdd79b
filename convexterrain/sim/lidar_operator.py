"""The human operator of the PU paper (Sec. IV): drives the robot over what it can traverse.

The operator is asked for a route (way-points of the scene). He drives it on a shortest
path that keeps the whole footprint on traversable cells, prefers to keep a margin from
obstacles, and never crosses a step between two cells higher than the robot climbs
(Dijkstra on the 8-connected grid of cells). A way-point the robot cannot reach is skipped:
the operator does not drive a robot where it cannot go. The path is smoothed (a moving
average over ``smooth`` metres, as a driver cuts the grid's corners) and resampled every
``ds`` metres into poses (x, y, heading).
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy import ndimage, sparse
from scipy.sparse.csgraph import dijkstra

from ..errors import DataError
from .lidar_robot import RobotSpec, cell_heights, traversable_cells
from .lidar_scene import Scene


def _free_space(scene: Scene, robot: RobotSpec, cell: float) -> tuple[np.ndarray, np.ndarray]:
    # Cells where the robot's centre may be: at least half the footprint's width (plus half
    # a cell, the centre's uncertainty within its cell) from any non-traversable cell; the
    # margin cost below keeps it further away where there is room.
    trav = traversable_cells(scene, robot, cell)
    clearance = ndimage.distance_transform_edt(trav) * cell
    return trav & (clearance > robot.width / 2 + cell / 2), clearance


def plan_path(scene: Scene, robot: RobotSpec, waypoints: list[tuple[float, float]], cell: float = 0.5,
              smooth: float = 2.0, ds: float = 0.1) -> np.ndarray:
    """Poses ``(n, 3)``: x, y, heading of the operator's drive along ``waypoints``.

    Raises
    ------
    DataError
        Fewer than two reachable way-points.
    """
    free, clearance = _free_space(scene, robot, cell)
    nx, ny = free.shape
    h = cell_heights(scene, cell)
    idx = np.arange(nx * ny).reshape(nx, ny)
    # Cost per metre: 1, plus a penalty near obstacles (a driver keeps away from them).
    cost = 1.0 + 2.0 * np.exp(-np.maximum(clearance - robot.width / 2, 0.0) / 0.5)
    rows, cols, w = [], [], []
    for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
        i0, i1, j0, j1 = max(0, -di), nx - max(0, di), max(0, -dj), ny - max(0, dj)
        a, b = idx[i0:i1, j0:j1], idx[i0 + di: i1 + di, j0 + dj: j1 + dj]
        fa, fb = free.ravel()[a.ravel()], free.ravel()[b.ravel()]
        ok = fa & fb & (np.abs(h.ravel()[a.ravel()] - h.ravel()[b.ravel()]) <= robot.max_step)
        length = cell * np.hypot(di, dj)
        rows.append(a.ravel()[ok])
        cols.append(b.ravel()[ok])
        w.append(length * 0.5 * (cost.ravel()[a.ravel()[ok]] + cost.ravel()[b.ravel()[ok]]))
    graph = sparse.coo_matrix((np.concatenate(w), (np.concatenate(rows), np.concatenate(cols))),
                              shape=(nx * ny, nx * ny)).tocsr()

    def node(p: tuple[float, float]) -> int | None:
        i, j = int((p[0] - scene.origin[0]) / cell), int((p[1] - scene.origin[1]) / cell)
        if not (0 <= i < nx and 0 <= j < ny):
            return None
        if free[i, j]:
            return int(idx[i, j])
        # The nearest free cell within 2 m stands in for a way-point on an obstacle's edge.
        near = np.argwhere(free[max(0, i - 4): i + 5, max(0, j - 4): j + 5])
        if near.size == 0:
            return None
        k = np.argmin(np.hypot(near[:, 0] - min(i, 4), near[:, 1] - min(j, 4)))
        return int(idx[max(0, i - 4) + near[k, 0], max(0, j - 4) + near[k, 1]])

    nodes = [n for n in (node(p) for p in waypoints) if n is not None]
    path: list[int] = []
    for start in nodes:
        if not path:
            path = [start]
            continue
        dist, pred = dijkstra(graph, directed=False, indices=path[-1], return_predecessors=True)
        if not np.isfinite(dist[start]):
            continue  # unreachable for this robot: skipped
        leg = [start]
        while leg[-1] != path[-1]:
            leg.append(int(pred[leg[-1]]))
        path.extend(leg[::-1][1:])
    if len(path) < 2:
        raise DataError(f"{robot.name} can reach fewer than two way-points of the route in scene {scene.name!r}")
    ij = np.column_stack(np.unravel_index(path, (nx, ny)))
    xy = (ij + 0.5) * cell + np.asarray(scene.origin)
    return _smooth_poses(xy, smooth, ds)


def _smooth_poses(xy: np.ndarray, smooth: float, ds: float) -> np.ndarray:
    seg = np.hypot(*np.diff(xy, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    keep = np.concatenate([[True], seg > 0])
    s, xy = s[keep], xy[keep]
    grid = np.arange(0.0, s[-1], ds)
    pts = np.column_stack([np.interp(grid, s, xy[:, 0]), np.interp(grid, s, xy[:, 1])])
    win = max(1, int(round(smooth / ds)))
    if pts.shape[0] > win:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            pts = ndimage.uniform_filter1d(pts, win, axis=0, mode="nearest")
    heading = np.unwrap(np.arctan2(*np.gradient(pts, axis=0)[:, ::-1].T))
    return np.column_stack([pts, heading])


def footprint_cells(poses: np.ndarray, robot: RobotSpec, cell: float, origin: tuple[float, float] = (0.0, 0.0),
                    spacing: float = 0.1) -> np.ndarray:
    """Unique ``(i, j)`` cells that intersect the robot's footprint along ``poses`` (the positive labels)."""
    u = np.arange(-robot.length / 2, robot.length / 2 + 1e-9, spacing)
    v = np.arange(-robot.width / 2, robot.width / 2 + 1e-9, spacing)
    uu, vv = (a.ravel() for a in np.meshgrid(u, v, indexing="ij"))
    c, s = np.cos(poses[:, 2:3]), np.sin(poses[:, 2:3])
    x = poses[:, 0:1] + c * uu - s * vv
    y = poses[:, 1:2] + s * uu + c * vv
    ij = np.column_stack([np.floor((x.ravel() - origin[0]) / cell), np.floor((y.ravel() - origin[1]) / cell)])
    return np.unique(ij.astype(np.int64), axis=0)
