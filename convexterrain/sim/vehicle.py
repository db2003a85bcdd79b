"""Vehicle dynamics of a Jackal-sized skid-steer robot: planar motion with slip, ride, power, battery.

The TRAL robot is a Clearpath Jackal (Sec. V-A). Modelled, in order of cause and effect:

* **Drive** (:class:`Drive`): the wheel speeds follow the commanded linear and angular
  velocity through a first-order motor loop (time constant ``MOTOR_TAU``), the
  acceleration bounded by traction ``friction · g``. The body moves at the wheel speed
  times ``1 - slip``; the longitudinal slip ratio grows with the terrain's base slip, with
  speed, with the uphill angle, with the traction used for acceleration, and with the
  local ground patch. A skid-steer turns less than its wheel-speed difference says: the
  yaw rate is scaled by ``1 - turn_slip``.
* **Ride** (:func:`ride`): each wheel rolls on the envelope of the ground under a wheel
  of radius ``WHEEL_RADIUS`` (the highest point of the wheel circle touching the
  heightfield profile), sunk into the ground by the local sinkage. The four contact heights
  give the ground heave, pitch and roll that the rigid (unsuspended) chassis would follow;
  the chassis follows them through a mass-spring-damper per mode whose stiffness is the tyre
  in series with the ground (``load / sinkage``: soft ground filters the ride). At low
  frequency the vertical acceleration is then ``v² h''(x)`` of the wheel-track profile.
* **Power** (:func:`electrical_power`): rolling resistance (plus compaction resistance,
  ∝ sinkage / wheel radius) and grade, inertia, the skid-steer turning moment, the work
  of lifting the chassis over bumps (not recovered), through a drive efficiency, plus an
  idle draw.
* **Battery** (:func:`battery_voltage`): open-circuit voltage falling with the state of
  charge, internal resistance, a first-order recovery; the voltage sags with the power drawn.

Not modelled: lateral sliding on side slopes, wheel lift-off and tip-over, suspension
(the Jackal has none), tyre deformation beyond a linear spring, motor thermal effects,
rutting by earlier passes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .heightfield import Heightfield, smoothed
from .terrain import TerrainParams

G = 9.81
MASS = 17.0  # kg, Jackal
TRACK = 0.37  # m between left and right wheels
WHEELBASE = 0.26  # m between front and rear axles
WHEEL_RADIUS = 0.098  # m
MOTOR_TAU = 0.12  # s, closed-loop wheel-speed response
TYRE_STIFFNESS = 30000.0  # N/m per tyre
TYRE_DAMPING_RATIO = 0.15
PITCH_INERTIA, ROLL_INERTIA = 0.44, 0.35  # kg m², a 0.5 × 0.43 × 0.25 m box of 17 kg
DRIVE_EFFICIENCY = 0.6
IDLE_POWER = 18.0  # W: computer, sensors, motor drivers
TURN_RESISTANCE = 0.5  # fraction of friction acting against the skid of a turning wheel
R_INTERNAL = 0.15  # Ω battery internal resistance


def _lookup(grid: np.ndarray, hf: Heightfield, x: float, y: float) -> float:
    """Scalar bilinear lookup (fast path for the closed-loop simulation)."""
    gx = min(max((x - hf.x0) / hf.cell, 0.0), grid.shape[1] - 1.000001)
    gy = min(max((y - hf.y0) / hf.cell, 0.0), grid.shape[0] - 1.000001)
    j, i = int(gx), int(gy)
    fx, fy = gx - j, gy - i
    return float((1 - fy) * ((1 - fx) * grid[i, j] + fx * grid[i, j + 1])
                 + fy * ((1 - fx) * grid[i + 1, j] + fx * grid[i + 1, j + 1]))


class Ground:
    """What the drive needs from the ground at a point: slope, slip, friction, resistance."""

    def __init__(self, hf: Heightfield):
        self.hf = hf
        # The grade the robot feels is averaged over its footprint (about a wheelbase).
        hs = smoothed(hf.support, 0.15, hf.cell).astype(np.float64)
        gy, gx = np.gradient(hs, hf.cell)
        self.gx, self.gy = gx.astype(np.float32), gy.astype(np.float32)

    def param(self, name: str, x: float, y: float) -> float:
        t = self.hf.terrain
        if isinstance(t, TerrainParams):
            return float(getattr(t, name))
        w = _lookup(self.hf.mix, self.hf, x, y)
        return (1 - w) * float(getattr(t.a, name)) + w * float(getattr(t.b, name))

    def grade(self, x: float, y: float, yaw: float) -> float:
        """Uphill angle (rad) along the heading."""
        hf = self.hf
        return math.atan(_lookup(self.gx, hf, x, y) * math.cos(yaw) + _lookup(self.gy, hf, x, y) * math.sin(yaw))


@dataclass
class Drive:
    """Planar state of the robot and its one-step update."""

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0
    v_left: float = 0.0  # wheel rim speeds, m/s
    v_right: float = 0.0
    v_body: float = 0.0  # forward ground speed, m/s
    yaw_rate: float = 0.0
    slip: float = 0.0

    def step(self, ground: Ground, v_cmd: float, w_cmd: float, dt: float) -> None:
        """Advance by ``dt`` under the command ``(v_cmd, w_cmd)``."""
        x, y = self.x, self.y
        mu = ground.param("friction", x, y)
        a_max = mu * G
        accel = []
        for side, target in (("v_left", v_cmd - 0.5 * TRACK * w_cmd), ("v_right", v_cmd + 0.5 * TRACK * w_cmd)):
            v = getattr(self, side)
            a = max(-a_max, min(a_max, (target - v) / MOTOR_TAU))
            setattr(self, side, v + a * dt)
            accel.append(a)
        v_wheel = 0.5 * (self.v_left + self.v_right)
        grade = ground.grade(x, y, self.yaw)
        s = (ground.param("slip_base", x, y) + ground.param("slip_speed", x, y) * abs(v_wheel)
             + ground.param("slip_slope", x, y) * max(0.0, grade)
             + 0.3 * abs(0.5 * (accel[0] + accel[1])) / a_max
             + _lookup(ground.hf.slip_offset, ground.hf, x, y))
        s = min(0.8, max(0.0, s))
        self.slip = s
        self.v_body = v_wheel * (1.0 - s)
        turn_slip = min(0.9, 0.3 + s)
        self.yaw_rate = (self.v_right - self.v_left) / TRACK * (1.0 - turn_slip)
        self.yaw += self.yaw_rate * dt
        self.x += self.v_body * math.cos(self.yaw) * dt
        self.y += self.v_body * math.sin(self.yaw) * dt


def wheel_contacts(hf: Heightfield, x: np.ndarray, y: np.ndarray, yaw: np.ndarray, n_arc: int = 9,
                   surface: np.ndarray | None = None) -> np.ndarray:
    """Contact heights (T, 4) of the wheels front-left, front-right, rear-left, rear-right.

    A wheel resting on a profile touches it where ``h(u) - (r - sqrt(r² - u²))`` is highest
    over the offsets ``|u| <= r`` along the heading: the wheel bridges pits narrower than
    itself and climbs onto bumps. The local sinkage is subtracted. ``surface`` defaults to
    the load-bearing ground (the compliant cover is pressed flat).
    """
    surface = hf.support if surface is None else surface
    c, s = np.cos(yaw), np.sin(yaw)
    u = np.linspace(-WHEEL_RADIUS, WHEEL_RADIUS, n_arc)
    drop = WHEEL_RADIUS - np.sqrt(WHEEL_RADIUS ** 2 - u ** 2)
    out = np.empty((x.shape[0], 4))
    for k, (ax, by) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        wx = x + 0.5 * WHEELBASE * ax * c - 0.5 * TRACK * by * s
        wy = y + 0.5 * WHEELBASE * ax * s + 0.5 * TRACK * by * c
        px = wx[:, None] + u[None, :] * c[:, None]
        py = wy[:, None] + u[None, :] * s[:, None]
        env = (hf.sample(surface, px, py) - drop[None, :]).max(axis=1)
        out[:, k] = env - hf.sample(hf.sinkage, wx, wy)
    return out


def ground_stiffness(sinkage: np.ndarray) -> np.ndarray:
    """Vertical stiffness per wheel (N/m) of tyre in series with ground (``load / sinkage``)."""
    load = MASS * G / 4
    k_ground = load / np.maximum(sinkage, 1e-6)
    return 1.0 / (1.0 / TYRE_STIFFNESS + 1.0 / k_ground)


@dataclass(frozen=True)
class Ride:
    """Chassis motion from the ground (sampled at the ride rate).

    Attributes hold (T,) arrays: ground-contact heave / pitch / roll (``*_ground``) and the
    chassis' heave ``z``, ``pitch``, ``roll`` with their rates and the heave acceleration.
    Pitch > 0 is nose down, roll > 0 is left side up (ROS convention).
    """

    z_ground: np.ndarray
    pitch_ground: np.ndarray
    roll_ground: np.ndarray
    z: np.ndarray
    z_rate: np.ndarray
    z_accel: np.ndarray
    pitch: np.ndarray
    pitch_rate: np.ndarray
    roll: np.ndarray
    roll_rate: np.ndarray


def ride(hf: Heightfield, t: np.ndarray, x: np.ndarray, y: np.ndarray, yaw: np.ndarray) -> Ride:
    """Chassis heave, pitch and roll over the trajectory (uniform ``t``), see the module docstring."""
    w = wheel_contacts(hf, x, y, yaw)
    z_g = w.mean(axis=1)
    pitch_g = np.arctan2(0.5 * (w[:, 2] + w[:, 3]) - 0.5 * (w[:, 0] + w[:, 1]), WHEELBASE)
    roll_g = np.arctan2(0.5 * (w[:, 0] + w[:, 2]) - 0.5 * (w[:, 1] + w[:, 3]), TRACK)
    k = ground_stiffness(hf.sample(hf.sinkage, x, y))
    # Soft ground dissipates: the damping ratio rises from the tyre's as the ground takes over.
    zeta = TYRE_DAMPING_RATIO + 0.5 * (1.0 - k / TYRE_STIFFNESS)
    wn = np.stack([np.sqrt(4 * k / MASS),
                   np.sqrt(4 * k * (0.5 * WHEELBASE) ** 2 / PITCH_INERTIA),
                   np.sqrt(4 * k * (0.5 * TRACK) ** 2 / ROLL_INERTIA)], axis=1)
    target = np.stack([z_g, pitch_g, roll_g], axis=1)
    dt = float(t[1] - t[0])
    rate_t = np.gradient(target, dt, axis=0)
    # Semi-implicit Euler of q'' = wn² (q_g - q) + 2 ζ wn (q_g' - q'), stable for wn dt < 2.
    q = target[0].copy()
    qd = np.zeros(3)
    Q = np.empty_like(target)
    QD = np.empty_like(target)
    QDD = np.empty_like(target)
    wn2 = wn * wn
    c2 = 2.0 * zeta[:, None] * wn
    for i in range(target.shape[0]):
        acc = wn2[i] * (target[i] - q) + c2[i] * (rate_t[i] - qd)
        qd = qd + acc * dt
        q = q + qd * dt
        Q[i], QD[i], QDD[i] = q, qd, acc
    return Ride(z_ground=z_g, pitch_ground=pitch_g, roll_ground=roll_g, z=Q[:, 0], z_rate=QD[:, 0],
                z_accel=QDD[:, 0], pitch=Q[:, 1], pitch_rate=QD[:, 1], roll=Q[:, 2], roll_rate=QD[:, 2])


def imu_signals(rd: Ride, v_body: np.ndarray, a_long: np.ndarray, yaw: np.ndarray, yaw_rate: np.ndarray):
    """Specific force and angular rate in the body frame (T, 3) each, noise-free.

    The accelerometer measures ``R_wbᵀ (a_world + g ẑ)``; the gyro the body rates from the
    Euler-angle rates (ZYX: yaw, pitch, roll).
    """
    cy, sy = np.cos(yaw), np.sin(yaw)
    a_lat = v_body * yaw_rate  # centripetal
    a_w = np.stack([a_long * cy - a_lat * sy, a_long * sy + a_lat * cy, rd.z_accel + G], axis=1)
    cp, sp = np.cos(rd.pitch), np.sin(rd.pitch)
    cr, sr = np.cos(rd.roll), np.sin(rd.roll)
    # Rows of R_wbᵀ applied to a_w (R_wb = Rz(yaw) Ry(pitch) Rx(roll)).
    ax_, ay_, az_ = a_w[:, 0], a_w[:, 1], a_w[:, 2]
    r00, r10, r20 = cy * cp, sy * cp, -sp
    r01, r11, r21 = cy * sp * sr - sy * cr, sy * sp * sr + cy * cr, cp * sr
    r02, r12, r22 = cy * sp * cr + sy * sr, sy * sp * cr - cy * sr, cp * cr
    f = np.stack([r00 * ax_ + r10 * ay_ + r20 * az_, r01 * ax_ + r11 * ay_ + r21 * az_,
                  r02 * ax_ + r12 * ay_ + r22 * az_], axis=1)
    gyro = np.stack([rd.roll_rate - yaw_rate * sp,
                     rd.pitch_rate * cr + yaw_rate * cp * sr,
                     -rd.pitch_rate * sr + yaw_rate * cp * cr], axis=1)
    return f, gyro


def electrical_power(hf: Heightfield, x, y, v_wheel, v_body, a_long, yaw_rate, grade, z_rate) -> np.ndarray:
    """Electrical power (W) drawn by the drive at each sample (see the module docstring)."""
    crr = hf.param("rolling_resistance", x, y) + hf.sample(hf.sinkage, x, y) / WHEEL_RADIUS * 0.5
    mu = hf.param("friction", x, y)
    f_trac = MASS * G * (crr * np.cos(grade) + np.sin(grade)) + MASS * a_long
    p_trac = f_trac * v_wheel  # wheel speed: the slip's share is lost in the ground
    # Skid-steer turning: each wheel's contact skids sideways at ~ |ω| · wheelbase / 2.
    p_turn = TURN_RESISTANCE * mu * MASS * G * np.abs(yaw_rate) * 0.5 * WHEELBASE
    p_bump = MASS * G * np.maximum(z_rate, 0.0)  # lifting the chassis; dropping back is not recovered
    p_mech = np.maximum(p_trac + p_turn + p_bump, -5.0)  # little regeneration
    return IDLE_POWER + np.where(p_mech > 0, p_mech / DRIVE_EFFICIENCY, p_mech * DRIVE_EFFICIENCY)


def battery_voltage(t: np.ndarray, power: np.ndarray, soc0: float, capacity_wh: float = 270.0) -> np.ndarray:
    """Terminal voltage under load: ``V = V_oc - I R`` with ``I = P / V``, first-order recovery (τ = 2 s)."""
    dt = np.diff(t, prepend=t[0])
    energy = np.cumsum(power * dt) / 3600.0
    soc = soc0 - energy / capacity_wh
    v_oc = 25.0 + 3.5 * soc  # Li-ion pack, 8 cells
    # Solve V² - V_oc V + P R = 0 for the higher root (the physical one).
    v_load = 0.5 * (v_oc + np.sqrt(np.maximum(v_oc ** 2 - 4 * power * R_INTERNAL, 0.0)))
    out = np.empty_like(v_load)
    v = v_load[0]
    for i in range(v_load.shape[0]):
        a = min(1.0, dt[i] / 2.0)
        v += a * (v_load[i] - v)
        out[i] = v
    return out
