"""A recorded drive: the operator's path, registered lidar scans and the footprint labels.

PU paper Sec. III–IV: after every ``d_P`` metres travelled a feature vector is computed per
cell; here one lidar revolution is taken per ``d_P`` window (at the pose where the window
ends; ``scans_per_window`` more revolutions spread over the window if asked), so a window's
points are what the lidar saw while the robot covered those ``d_P`` metres. The scans are
registered (points in the world frame, exact poses), as with the paper's Applanix system.
The cells the footprint covered during the window are its positive labels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from ..errors import DataError
from .lidar import Lidar
from .lidar_operator import footprint_cells, plan_path
from .lidar_robot import RobotSpec
from .lidar_scene import Scene


@dataclass
class LidarTrack:
    """One drive of ``robot`` through ``scene``; window ``k`` covers ``s[k] − d_P < s ≤ s[k]``.

    Attributes
    ----------
    poses : ndarray (n, 3)
        The operator's path (x, y, heading), about every 0.1 m, up to the last window.
    s : ndarray (W,)
        Distance travelled at the end of each window (m).
    points, remission : list of ndarray
        Registered points (M_k, 3) and remissions (M_k,) of window ``k``.
    footprint : list of ndarray
        ``(i, j)`` cells of side ``cell`` covered by the footprint during window ``k``.
    """

    scene: Scene
    robot: RobotSpec
    cell: float
    d_P: float
    poses: np.ndarray
    s: np.ndarray
    points: list[np.ndarray]
    remission: list[np.ndarray]
    footprint: list[np.ndarray]


def _ground_under(scene: Scene, robot: RobotSpec, pose: np.ndarray) -> float:
    # Mean ground height under the centre and the four edges of the footprint.
    x, y, yaw = pose
    c, s = np.cos(yaw), np.sin(yaw)
    hl, hw = robot.length / 2, robot.width / 2
    offs = np.array([[0, 0], [hl, 0], [-hl, 0], [0, hw], [0, -hw]])
    px = x + c * offs[:, 0] - s * offs[:, 1]
    py = y + s * offs[:, 0] + c * offs[:, 1]
    nx, ny = scene.shape
    i = np.clip(((px - scene.origin[0]) / scene.res).astype(int), 0, nx - 1)
    j = np.clip(((py - scene.origin[1]) / scene.res).astype(int), 0, ny - 1)
    return float(scene.ground[i, j].mean())


def record_track(scene: Scene, robot: RobotSpec, route: str | list[tuple[float, float]], lidar: Lidar | None = None,
                 *, cell: float = 0.5, d_P: float = 0.5, max_length: float | None = None, scans_per_window: int = 1,
                 seed: int | np.random.SeedSequence = 0, progress: bool = False) -> LidarTrack:
    """Drive ``robot`` along ``route`` (a name in ``scene.routes`` or way-points) and record it.

    Parameters
    ----------
    cell : float
        Side of the grid cells of the labels (the map resolution r).
    d_P : float
        Distance between feature computations (the paper's 0.5 m).
    max_length : float, optional
        Stop after this many metres (shorter runs for tests and ``--quick``).
    scans_per_window : int
        Lidar revolutions per window.
    """
    lidar = lidar or Lidar()
    if isinstance(route, str):
        if route not in scene.routes:
            raise DataError(f"scene {scene.name!r} has no route {route!r}; it has {sorted(scene.routes)}")
        route = scene.routes[route]
    if d_P <= 0 or scans_per_window < 1:
        raise DataError(f"d_P must be positive and scans_per_window >= 1, got {d_P}, {scans_per_window}")
    poses = plan_path(scene, robot, route, cell=cell)
    # Distance travelled at each pose (the smoothed path's poses are not exactly equidistant).
    s_pose = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(poses[:, :2], axis=0).T))])
    length = float(s_pose[-1]) if max_length is None else min(float(s_pose[-1]), max_length)
    ends = np.arange(d_P, length + 1e-9, d_P)
    if ends.size == 0:
        raise DataError(f"the drive of {robot.name} is shorter than d_P = {d_P} m")
    rng = np.random.default_rng(seed)
    points, remission, footprint = [], [], []
    for e in tqdm(ends, desc=f"{scene.name}/{robot.name} scans", disable=not progress, leave=False):
        k0, k1 = np.searchsorted(s_pose, [e - d_P, e])
        k1 = min(int(k1), len(poses) - 1)
        window = poses[k0: k1 + 1]
        pts, rem = [], []
        for q in np.linspace(k1, k0, scans_per_window, endpoint=False).astype(int):
            origin = np.array([poses[q, 0], poses[q, 1], _ground_under(scene, robot, poses[q]) + robot.lidar_height])
            p, r = lidar.scan(scene, origin, rng, yaw=poses[q, 2], offset=rng.uniform())
            pts.append(p)
            rem.append(r)
        points.append(np.concatenate(pts))
        remission.append(np.concatenate(rem))
        footprint.append(footprint_cells(window, robot, cell, scene.origin))
    return LidarTrack(scene, robot, cell, d_P, poses[s_pose <= length + 1e-9], ends, points, remission, footprint)
