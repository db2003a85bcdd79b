"""One driving run: ground, expert, robot, sensors and the camera frames that are kept.

A run (TRAL paper Sec. V-A) is 10–25 s of an expert driving the robot in a straight line
over one terrain. :func:`simulate_run` generates, from one seed,

1. the ground (:mod:`.heightfield`) and the run's light;
2. the closed loop at 100 Hz: the expert (:mod:`.expert`) perceives the ground ahead at
   50 Hz and commands; the drive (:mod:`.vehicle`) follows with slip;
3. the ride at 400 Hz over the driven trajectory (wheel contacts, chassis dynamics), the
   IMU, odometry, motor, power and battery streams at their native rates
   (:mod:`.sensors`), and their linear resampling to the 30 Hz camera clock;
4. the camera frames asked for (:mod:`.camera`), rendered only when kept.

Seeds: every random component draws from its own generator, derived statelessly from the
run's ``SeedSequence`` (``spawn_key + (component,)``; frames additionally by frame index),
so a run does not depend on which other runs or frames are simulated, nor in which order.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass, field

import numpy as np

from ..errors import DataError
from ..timeseries import resample_linear
from .camera import Camera, Frame
from .conditions import SensingConditions, spread_range
from .expert import Expert
from .heightfield import Heightfield, make_heightfield
from .sensors import RATES, block_mean, clock
from .terrain import MixedTerrain, Terrain, TerrainParams, resolve_terrain
from .vehicle import WHEEL_RADIUS, Drive, Ground, battery_voltage, electrical_power, imu_signals, ride

CAMERA_RATE = 30.0  # Hz (Sec. V-A)
CAMERA_START = 0.05  # s; the first frame, after every stream has its first sample
DURATION_RANGE = (10.0, 25.0)  # s (Sec. V-A)
SIM_RATE = 100.0  # Hz, closed loop
RIDE_RATE = 400.0  # Hz, ride dynamics (4 ride samples per IMU sample)
MIN_SIDE = 64  # pixels; the feature extractors need at least this

# Components of a run's seed (stable numbering: changing it changes every dataset).
_DURATION, _GROUND, _LIGHT, _EXPERT, _DRIVE, _SENSORS, _CAMERA = range(7)


def run_seed(seed: int, terrain_name: str, j: int) -> np.random.SeedSequence:
    """Seed of run ``j`` of a terrain (independent of every other run)."""
    return np.random.SeedSequence(seed, spawn_key=(zlib.crc32(terrain_name.encode()), j))


def as_seed_sequence(seed: object) -> np.random.SeedSequence:
    """``SeedSequence`` from an int seed or an existing sequence; anything else is a ``DataError``."""
    if isinstance(seed, np.random.SeedSequence):
        return seed
    if isinstance(seed, int | np.integer) and not isinstance(seed, bool) and seed >= 0:
        return np.random.SeedSequence(int(seed))
    raise DataError(f"seed must be a non-negative int or a numpy SeedSequence, got {seed!r}")


def child_rng(ss: np.random.SeedSequence, *key: int) -> np.random.Generator:
    """Generator of sub-component ``key`` of ``ss`` (stateless: same key, same stream)."""
    return np.random.default_rng(np.random.SeedSequence(ss.entropy, spawn_key=tuple(ss.spawn_key) + tuple(key)))


def run_duration(seed: object) -> float:
    """Duration (s) of the run with this seed, without simulating it."""
    return float(child_rng(as_seed_sequence(seed), _DURATION).uniform(*DURATION_RANGE))


def frame_times(duration: float) -> np.ndarray:
    """Camera timestamps of a run (30 Hz from ``CAMERA_START``, inside the run)."""
    n = int(np.floor((duration - CAMERA_START) * CAMERA_RATE)) + 1
    return CAMERA_START + np.arange(n) / CAMERA_RATE


def check_resolution(width: object, height: object) -> tuple[int, int]:
    for name, v in (("width", width), ("height", height)):
        if not isinstance(v, int | np.integer) or isinstance(v, bool):
            raise DataError(f"{name} must be an integer number of pixels, got {v!r}")
        if v < MIN_SIDE:
            raise DataError(f"{name} = {v} is below the minimum resolution of {MIN_SIDE} pixels")
        if v > 4096:
            raise DataError(f"{name} = {v} is above 4096 pixels")
    return int(width), int(height)


@dataclass
class Run:
    """Everything one run produced.

    Attributes
    ----------
    terrain : str
        Terrain name.
    duration : float
        Seconds.
    streams : dict of str -> (t, values)
        Native-rate streams (see :mod:`.sensors` for names, rates and units).
    frame_times : ndarray (F,)
        Camera timestamps.
    controls : ndarray (F, 2)
        Expert linear (m/s) and angular (rad/s) velocity at the camera timestamps, the
        demonstrations (linear interpolation of the 50 Hz command stream).
    resampled : dict of str -> ndarray (F, k)
        Every stream linearly interpolated at the camera timestamps (the paper's 30 Hz data).
    truth : dict of str -> ndarray (F,)
        Quantities no sensor gives directly, at the camera timestamps: slip ratio, body
        speed, lateral position, yaw, heave acceleration of the ground contact.
    frames : list of Frame
        The rendered frames that were asked for.
    """

    terrain: str
    duration: float
    streams: dict[str, tuple[np.ndarray, np.ndarray]]
    frame_times: np.ndarray
    controls: np.ndarray
    resampled: dict[str, np.ndarray]
    truth: dict[str, np.ndarray]
    frames: list[Frame] = field(default_factory=list)
    # Rendering state (kept so that more frames can be rendered on demand).
    _hf: Heightfield | None = field(default=None, repr=False)
    _radiance: np.ndarray | None = field(default=None, repr=False)
    _sky: tuple[float, float, float] = field(default=(0.7, 0.75, 0.8), repr=False)
    _poses: np.ndarray | None = field(default=None, repr=False)
    _camera: Camera | None = field(default=None, repr=False)
    _ss: np.random.SeedSequence | None = field(default=None, repr=False)

    @property
    def n_frames(self) -> int:
        return int(self.frame_times.shape[0])

    def render(self, index: int) -> Frame:
        """Render camera frame ``index`` (deterministic: its noise depends on the index only)."""
        if not 0 <= index < self.n_frames:
            raise DataError(f"frame index {index} out of range 0..{self.n_frames - 1}")
        rng = child_rng(self._ss, _CAMERA, int(index))
        return self._camera.render(self._hf, self._radiance, tuple(self._poses[index]), rng, self._sky,
                                   t=float(self.frame_times[index]), index=int(index))

    def window(self, stream: str, index: int, seconds: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """Native samples of ``stream`` in the ``seconds`` up to frame ``index`` (inclusive)."""
        t, v = self.streams[stream]
        t1 = self.frame_times[index]
        sel = (t > t1 - seconds) & (t <= t1)
        return t[sel], v[sel]


def _lighting(terrain: Terrain, rng: np.random.Generator, spread: float = 1.0):
    p = terrain.a if isinstance(terrain, MixedTerrain) else terrain
    elev = math.radians(rng.uniform(*p.sun_elevation_deg))
    azim = rng.uniform(0, 2 * math.pi)
    light = np.array([math.cos(elev) * math.cos(azim), math.cos(elev) * math.sin(azim), math.sin(elev)])
    intensity = float(rng.uniform(*spread_range(*p.light_intensity, spread)))
    sky = (0.55, 0.55, 0.52) if p.indoor else (0.75, 0.80, 0.90)
    return light, intensity, p.ambient, tuple(min(1.0, s * intensity) for s in sky)


def _closed_loop(hf: Heightfield, expert: Expert, duration: float):
    ground = Ground(hf)
    drive = Drive()
    n = int(np.ceil((duration + 0.1) * SIM_RATE)) + 1
    dt = 1.0 / SIM_RATE
    per = int(round(SIM_RATE / RATES["command"]))
    rec = np.empty((n, 8))
    cmd_t, cmd = [], []
    v_cmd = w_cmd = 0.0
    slip_felt = 0.0
    for i in range(n):
        if i % per == 0:
            v_cmd, w_cmd = expert.step(drive.x, drive.y, drive.yaw, slip_felt)
            cmd_t.append(i * dt)
            cmd.append((v_cmd, w_cmd))
        drive.step(ground, v_cmd, w_cmd, dt)
        # The operator notices slip as the robot lags behind its wheels, over about a second.
        slip_felt += (drive.slip - slip_felt) * dt / 1.0
        rec[i] = (drive.x, drive.y, drive.yaw, drive.v_left, drive.v_right, drive.v_body, drive.yaw_rate, drive.slip)
    t = np.arange(n) * dt
    return t, rec, np.asarray(cmd_t), np.asarray(cmd), ground


def simulate_run(terrain: object, seed: object, duration: float | None = None, width: int = 640, height: int = 480,
                 keep_frames: object = None, conditions: SensingConditions | None = None) -> Run:
    """Simulate one run (TRAL paper Sec. V-A).

    Parameters
    ----------
    terrain : str, TerrainParams or MixedTerrain
        ``"concrete"``, ``"grass"``, ``"mud"``, ``"pebble"``, ``"rock"``, ``"a+b"`` for a
        mixture, or parameters.
    seed : int or numpy.random.SeedSequence
        Everything random in the run derives from it.
    duration : float, optional
        Seconds, 1–60; by default drawn uniformly in 10–25 s from the seed.
    width, height : int
        Camera resolution (at least 64).
    keep_frames : None, "all", or sequence of int
        Camera frames to render. ``None`` renders none (streams only; frames can be
        rendered later with :meth:`Run.render`), ``"all"`` renders all of them (a 25 s run at
        640 × 480 is 750 frames of ~5.7 MB each: prefer a selection or :meth:`Run.render`).
    conditions : SensingConditions, optional
        Camera and IMU noise and the spread of the light between runs
        (:mod:`.conditions`); the default changes nothing.

    Returns
    -------
    Run

    Raises
    ------
    DataError
        Unknown terrain, bad seed, duration, resolution or frame indices.
    """
    params = resolve_terrain(terrain)
    ss = as_seed_sequence(seed)
    if conditions is None:
        conditions = SensingConditions()
    if not isinstance(conditions, SensingConditions):
        raise DataError(f"conditions must be SensingConditions, got {type(conditions).__name__}")
    width, height = check_resolution(width, height)
    if duration is None:
        duration = run_duration(ss)
    if not isinstance(duration, int | float) or not 1.0 <= float(duration) <= 60.0:
        raise DataError(f"duration must be between 1 and 60 s, got {duration!r}")
    duration = float(duration)
    times = frame_times(duration)
    if keep_frames is None:
        keep = np.zeros(0, dtype=np.int64)
    elif isinstance(keep_frames, str) and keep_frames == "all":
        keep = np.arange(times.shape[0])
    else:
        keep = np.asarray(keep_frames)
        if keep.ndim != 1 or (keep.size and keep.dtype.kind not in "iu"):
            raise DataError("keep_frames must be None, 'all' or a 1-D sequence of frame indices")
        if keep.size and (keep.min() < 0 or keep.max() >= times.shape[0]):
            raise DataError(f"keep_frames must lie in 0..{times.shape[0] - 1} for a {duration:.2f} s run")

    # 1. Ground and light. The ground reaches beyond anything the expert can drive in `duration`.
    hf = make_heightfield(params, child_rng(ss, _GROUND), length=1.15 * 1.1 * 1.5 * duration + 1.0)
    light, intensity, ambient, sky = _lighting(params, child_rng(ss, _LIGHT), conditions.illumination_spread)

    # 2. Closed loop.
    expert = Expert(hf, child_rng(ss, _EXPERT), duration + 0.2)
    t, rec, cmd_t, cmd, ground = _closed_loop(hf, expert, duration)
    x, y, yaw, v_l, v_r, v_b, w_b, slip = rec.T

    # 3. Ride at 400 Hz over the trajectory, then the sensors.
    t_r = np.arange(int(np.floor(t[-1] * RIDE_RATE)) + 1) / RIDE_RATE
    xr, yr, yawr = (np.interp(t_r, t, a) for a in (x, y, yaw))
    vbr, wbr = np.interp(t_r, t, v_b), np.interp(t_r, t, w_b)
    vwr = np.interp(t_r, t, 0.5 * (v_l + v_r))
    rd = ride(hf, t_r, xr, yr, yawr)
    a_long = np.gradient(vbr, 1.0 / RIDE_RATE)
    f_b, gyro_b = imu_signals(rd, vbr, a_long, yawr, wbr)
    grade = np.array([ground.grade(a, b, c) for a, b, c in zip(xr[::4], yr[::4], yawr[::4])])
    grade = np.interp(t_r, t_r[::4], grade)
    power_r = electrical_power(hf, xr, yr, vwr, vbr, a_long, wbr, grade, rd.z_rate)

    rs = child_rng(ss, _SENSORS)
    streams: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    # IMU: integrates 4 ride samples per reading; noise, bias, drivetrain vibration ~ speed.
    k = int(RIDE_RATE / RATES["imu"])
    f_i, g_i, v_i = block_mean(f_b, k), block_mean(gyro_b, k), block_mean(vbr, k)
    t_imu = clock(rs, duration + 0.05, RATES["imu"])
    m = min(t_imu.shape[0], f_i.shape[0])
    t_imu, f_i, g_i, v_i = t_imu[:m], f_i[:m], g_i[:m], v_i[:m]
    # White-noise densities scaled by SensingConditions.imu_noise (× 1.0 is exact: default unchanged).
    w_imu = conditions.imu_noise
    acc = f_i + rs.normal(0, 0.03, 3) + rs.standard_normal(f_i.shape) * (w_imu * (0.04 + 0.03 * np.abs(v_i)))[:, None]
    gyr = g_i + rs.normal(0, 0.002, 3) + rs.standard_normal(g_i.shape) * (0.004 * w_imu)
    streams["imu"] = (t_imu, np.hstack([acc, gyr]))

    def at(tt, a):
        return np.interp(tt, t_r, a)

    t_od = clock(rs, duration + 0.05, RATES["odometry"])
    wl, wr = np.interp(t_od, t, v_l), np.interp(t_od, t, v_r)
    enc = rs.standard_normal((t_od.shape[0], 2)) * 0.003
    body = at(t_od, vbr) + rs.standard_normal(t_od.shape[0]) * 0.01
    streams["odometry"] = (t_od, np.column_stack([wl + enc[:, 0], wr + enc[:, 1], body]))
    t_mo = clock(rs, duration + 0.05, RATES["motor"])
    mot = np.column_stack([np.interp(t_mo, t, v_l), np.interp(t_mo, t, v_r)]) / WHEEL_RADIUS
    streams["motor"] = (t_mo, mot + rs.standard_normal(mot.shape) * 0.02)
    t_pw = clock(rs, duration + 0.05, RATES["power"])
    # Power meters average over their period: a 50 ms running mean of the 400 Hz power.
    pw_avg = np.convolve(power_r, np.ones(20) / 20, mode="same")
    streams["power"] = (t_pw, (at(t_pw, pw_avg) + rs.standard_normal(t_pw.shape[0]) * 1.0)[:, None])
    soc0 = float(child_rng(ss, _LIGHT, 1).uniform(0.4, 1.0))
    volt = battery_voltage(t_r, power_r, soc0)
    t_bt = clock(rs, duration + 0.05, RATES["battery"])
    streams["battery"] = (t_bt, (at(t_bt, volt) + rs.standard_normal(t_bt.shape[0]) * 0.01)[:, None])
    streams["command"] = (cmd_t, cmd)

    resampled = {name: resample_linear(ts, vs, times) for name, (ts, vs) in streams.items()}
    controls = resampled["command"].copy()
    truth = {"slip": np.interp(times, t, slip), "body_speed": np.interp(times, t, v_b),
             "lateral": np.interp(times, t, y), "yaw": np.interp(times, t, yaw),
             "heave_accel": at(times, rd.z_accel), "power": at(times, power_r)}
    poses = np.column_stack([at(times, xr), at(times, yr), at(times, rd.z), at(times, rd.roll),
                             at(times, rd.pitch), at(times, yawr)])
    run = Run(terrain=params.name, duration=duration, streams=streams, frame_times=times, controls=controls,
              resampled=resampled, truth=truth, _hf=hf, _radiance=hf.radiance(light, intensity, ambient), _sky=sky,
              _poses=poses, _camera=Camera(width, height, conditions.camera_noise), _ss=ss)
    run.frames = [run.render(int(i)) for i in keep]
    return run


__all__ = ["Run", "simulate_run", "run_duration", "frame_times", "TerrainParams", "CAMERA_RATE"]
