"""Path following for a differential-drive rover, Eqs. (16)–(20) of the RTILE paper (Sec. 3.3)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import as_real_array
from ..errors import DataError


@dataclass(frozen=True)
class FollowerGains:
    """Control parameters of Table 2 (CRAB rover) and the autonomous speed of Table 1."""

    k_alpha: float = 0.2  # s^-1, Eq. (17)
    k_rho: float = 0.097  # s^-1, Eq. (16)
    delta1: float = 0.285  # m, Eq. (16): slow down closer than this to the goal
    delta2: float = 0.507  # m, Eq. (18): switch to the next waypoint closer than this
    v_max: float = 0.06  # m/s, Table 1 ("speed autonomous")


def _wrap(angle: float) -> float:
    return float((angle + np.pi) % (2 * np.pi) - np.pi)


class PathFollower:
    """Follow a trace of waypoints (x, y) in metres to its last point, the goal.

    Eq. (18) picks the target waypoint tr: the current one tr_i while it is farther than
    δ2, else the next one (the index then advances for good). Eq. (16) sets the
    translational speed from ρ, the distance to the goal, and Eq. (17) the rotational speed
    from α, the angle between the heading and the direction to tr.
    """

    def __init__(self, trace_xy, gains: FollowerGains | None = None):
        self.gains = gains or FollowerGains()
        self.set_trace(trace_xy)

    def set_trace(self, trace_xy) -> None:
        """Replace the trace (after replanning); following restarts at its first waypoint."""
        tr = as_real_array(trace_xy, "trace", allow_nan=True, allow_inf=True)
        if tr.ndim != 2 or tr.shape[1] != 2 or len(tr) < 1 or not np.isfinite(tr).all():
            raise DataError(f"trace must be a finite (n, 2) array of waypoints, got shape {tr.shape}")
        self.trace = tr
        self.i = 0

    def command(self, x: float, y: float, theta: float) -> tuple[float, float]:
        """(v_trans [m/s], v_rot [rad/s]) for the pose (x, y, θ), Eqs. (16)–(18)."""
        g = self.gains
        x, y, theta = (float(as_real_array(v, n, ndim=0)) for v, n in ((x, "x"), (y, "y"), (theta, "theta")))
        pos = np.array([x, y])
        while self.i < len(self.trace) - 1 and np.hypot(*(self.trace[self.i] - pos)) <= g.delta2:
            self.i += 1  # Eq. (18)
        tr = self.trace[self.i]
        rho = float(np.hypot(*(self.trace[-1] - pos)))
        alpha = _wrap(np.arctan2(tr[1] - y, tr[0] - x) - theta)
        v_trans = g.k_rho * rho if rho < g.delta1 else g.v_max  # Eq. (16)
        v_rot = g.k_alpha * alpha  # Eq. (17)
        return v_trans, v_rot


def virtual_wheel(v_trans: float, v_rot: float, d_l: float = 0.648) -> tuple[float, float]:
    """Steering angle η_v and speed ω_v of the CRAB's virtual front wheel, Eqs. (19)–(20).

    ``d_l`` is the rover length between front and back wheels (Table 1: 2 × 0.324 m).
    The simulated rover (:mod:`convexterrain.sim.rover`) moves as the differential robot
    the controller assumes, so this conversion is the interface to the real CRAB motors.
    """
    v_trans, v_rot, d_l = (float(as_real_array(v, n, ndim=0)) for v, n in
                           ((v_trans, "v_trans"), (v_rot, "v_rot"), (d_l, "d_l")))
    eta = float(np.arctan2(v_rot * d_l / 2, v_trans))
    return eta, float(v_trans / np.cos(eta))  # v_trans = 0 gives η = ±π/2 and ω_v = 0
