"""The two robots of the PU traversability paper (Sec. V, Fig. 1) and what each can traverse.

A robot is a footprint, a lidar mount and physical limits. Whether a grid cell of side
``r`` is traversable follows from the scene alone (:func:`traversable_cells`): every pixel
of the cell must be free of rigid objects, of woody vegetation and of grass taller than the
robot pushes through; loose ground must be acceptable to the robot; the ground's height
range within the cell must not exceed the step the robot climbs, and its mean slope the
slope it climbs. This is the simulator's ground truth, the counterpart of the paper's
hand-labelled maps; no classifier ever sees it.

* **Robot1**: high clearance, good motor power and stability (the paper: urban and outer
  urban, dirt roads, grass of different heights).
* **Robot2**: urban only: low clearance, weak motors (needs firm, paved ground), small
  wheels (curbs are too high; it crosses between street and walkway at curb cuts).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DataError
from .lidar_scene import Scene


@dataclass(frozen=True)
class RobotSpec:
    """Footprint, sensor mount and limits of a robot.

    Attributes
    ----------
    length, width : float
        Footprint (m); the cells it covers while driven are the positive labels (Sec. IV).
    lidar_height : float
        Height of the lidar's optical centre above the ground (m).
    max_step : float
        Largest height range of the ground inside one cell it drives over (m).
    max_slope_deg : float
        Steepest mean ground slope of a cell (degrees).
    max_grass : float
        Tallest compliant vegetation it drives through (m); woody vegetation never.
    firm_ground_only : bool
        Whether it needs paved ground.
    """

    name: str
    length: float
    width: float
    lidar_height: float
    max_step: float
    max_slope_deg: float
    max_grass: float
    firm_ground_only: bool


ROBOT1 = RobotSpec("robot1", length=1.1, width=0.8, lidar_height=1.3, max_step=0.18, max_slope_deg=25.0,
                   max_grass=0.6, firm_ground_only=False)
ROBOT2 = RobotSpec("robot2", length=0.6, width=0.45, lidar_height=0.75, max_step=0.05, max_slope_deg=10.0,
                   max_grass=0.0, firm_ground_only=True)
ROBOTS = {r.name: r for r in (ROBOT1, ROBOT2)}


def cell_pixels(scene: Scene, cell: float) -> int:
    """Pixels per cell side; a cell must be a whole number of scene pixels."""
    k = round(cell / scene.res)
    if k < 1 or abs(k * scene.res - cell) > 1e-9:
        raise DataError(f"cell size {cell} m must be a whole multiple of the scene resolution {scene.res} m")
    return k


def _blocks(a: np.ndarray, k: int) -> np.ndarray:
    nx, ny = a.shape[0] // k, a.shape[1] // k
    return a[: nx * k, : ny * k].reshape(nx, k, ny, k).swapaxes(1, 2).reshape(nx, ny, k * k)


def traversable_cells(scene: Scene, robot: RobotSpec, cell: float) -> np.ndarray:
    """Ground truth: bool ``(nx, ny)`` grid of cells of side ``cell`` (from the scene's origin).

    See the module docstring for the rule; a mixed cell (part obstacle) is not traversable,
    which is the paper's conservative labelling of cluttered areas.
    """
    k = cell_pixels(scene, cell)
    ok_pixel = (scene.solid <= 0) & ~(scene.woody & (scene.veg > 0)) & (scene.veg <= robot.max_grass)
    if robot.firm_ground_only:
        ok_pixel &= scene.firm
    g = _blocks(scene.ground, k)
    gx, gy = np.gradient(scene.ground, scene.res)
    slope = np.degrees(np.arctan(np.hypot(_blocks(gx, k).mean(axis=2), _blocks(gy, k).mean(axis=2))))
    return (_blocks(ok_pixel, k).all(axis=2) & (np.ptp(g, axis=2) <= robot.max_step)
            & (slope <= robot.max_slope_deg))


def cell_heights(scene: Scene, cell: float) -> np.ndarray:
    """Mean ground height of each cell (for the operator's step check between cells)."""
    return _blocks(scene.ground, cell_pixels(scene, cell)).mean(axis=2)
