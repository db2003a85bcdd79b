"""The six-wheeled CRAB rover in a :class:`~convexterrain.sim.rover_world.RoverWorld`.

Krebs et al. 2010, Sec. 3.2 and Table 1. The rover moves as the differential robot its
controller assumes (Sec. 3.3; the CRAB's double Ackermann steering realises the same planar
(v, ω) without slip on flat ground). Its sensors read the world:

* each wheel's height follows the ground under it (asperities, sticks, undulation) through
  the first-order lag of the soil's compliant layer;
* the chassis attitude follows from the six wheel heights through the bogies and the
  differential: pitch per side = (z_front − z_back) / (2 · 0.324 m), roll from the left and
  right bogie pivots; the IMU (Xsens MT9-B) reports Euler angles with white noise;
* the four bogie angle sensors MR_b report the front and back bogie angles relative to the
  chassis, with the noise that made the paper low-pass them (Eq. 24);
* a forward camera (43° horizontal field of view) images the ground: each pixel's ray hits
  the flat ground, whose reflectance is lit by an illumination that changes from image to
  image (brightness and a slight colour cast), plus sensor noise and 8-bit quantisation.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import DataError
from .rover_world import RoverWorld


@dataclass(frozen=True)
class RoverGeometry:
    """CRAB dimensions, Table 1."""

    width: float = 0.773
    front_to_middle: float = 0.324
    middle_to_back: float = 0.324
    ground_clearance: float = 0.2
    wheel_diameter: float = 0.196
    wheel_width: float = 0.1
    mass: float = 37.25
    speed_autonomous: float = 0.06

    @property
    def half_track(self) -> float:
        """Lateral distance of the wheel centres from the rover's axis."""
        return (self.width - self.wheel_width) / 2

    @property
    def wheel_offsets(self) -> np.ndarray:
        """(6, 2) body-frame (forward, left) wheel positions: FL, ML, BL, FR, MR, BR."""
        x = [self.front_to_middle, 0.0, -self.middle_to_back]
        y = self.half_track
        return np.array([[xi, y] for xi in x] + [[xi, -y] for xi in x])


@dataclass(frozen=True)
class CameraModel:
    """Forward pinhole camera; the paper gives its 43° field of view (Sec. 3.2).

    Mounting height, tilt and resolution are not in the paper: the values are a webcam on a
    mast of a rover this size, at a reduced resolution to keep the simulation cheap.
    """

    hfov_deg: float = 43.0
    width: int = 128
    height: int = 96
    mount_height: float = 0.65
    mount_forward: float = 0.35
    tilt_deg: float = 25.0

    def rays(self) -> np.ndarray:
        """(H·W, 3) ray directions in the rover frame (forward, left, up)."""
        fx = (self.width / 2) / np.tan(np.radians(self.hfov_deg) / 2)
        u, v = np.meshgrid(np.arange(self.width) + 0.5, np.arange(self.height) + 0.5)
        t = np.radians(self.tilt_deg)
        f = np.array([np.cos(t), 0.0, -np.sin(t)])
        right = np.array([0.0, -1.0, 0.0])
        up = np.array([np.sin(t), 0.0, np.cos(t)])
        du = ((u - self.width / 2) / fx).ravel()[:, None]
        dv = ((v - self.height / 2) / fx).ravel()[:, None]
        return f + du * right - dv * up


@dataclass(frozen=True)
class SensorNoise:
    """Noise levels of the simulated sensors."""

    imu_sigma: float = 2e-5  # rad, white noise of the (internally filtered) Euler angles at 50 Hz
    mr_sigma: float = 2e-3  # rad, magneto-resistive bogie angle sensors ("quite noisy", Sec. 3.4.2)
    pixel_sigma: float = 0.01  # relative to full scale
    illumination: tuple[float, float] = (0.65, 1.25)  # brightness range between images
    colour_cast: float = 0.03  # relative per-channel gain spread between images


#: Lighting of the indoor tests (1 and 3: a hall, stable lamps) and of the outdoor Test 4
#: (daylight: clouds change the brightness and the colour temperature between images).
INDOOR = SensorNoise(illumination=(0.92, 1.08), colour_cast=0.01)
OUTDOOR = SensorNoise()


@dataclass
class Streams:
    """Sensor streams sampled every ``dt`` seconds."""

    dt: float
    t: list = field(default_factory=list)
    pose: list = field(default_factory=list)  # (x, y, θ)
    wheels: list = field(default_factory=list)  # (6, 2) world positions
    euler: list = field(default_factory=list)  # (roll, pitch, yaw)
    mr: list = field(default_factory=list)  # (left front, left back, right front, right back)

    def arrays(self) -> dict[str, np.ndarray]:
        if not self.t:
            raise DataError("no samples recorded yet")
        return {k: np.concatenate(getattr(self, k)) for k in ("t", "pose", "wheels", "euler", "mr")}


class Rover:
    """The CRAB rover: drive it with (v, ω), read its IMU, suspension sensors and camera.

    Parameters
    ----------
    world : RoverWorld
    pose : (x, y, θ)
    seed : int or SeedSequence
        Seed of the sensor noise and of the illumination.
    dt : float
        Sampling period of the IMU and suspension sensors (50 Hz).
    """

    def __init__(self, world: RoverWorld, pose, *, seed: int | np.random.SeedSequence = 0, dt: float = 0.02,
                 geometry: RoverGeometry | None = None, camera: CameraModel | None = None,
                 noise: SensorNoise | None = None):
        self.world = world
        self.geometry = geometry or RoverGeometry()
        self.camera = camera or CameraModel()
        self.noise = noise or SensorNoise()
        self.rng = np.random.default_rng(seed)
        self.pose = np.asarray(pose, dtype=float).copy()
        if self.pose.shape != (3,) or not np.isfinite(self.pose).all():
            raise DataError(f"pose must be finite (x, y, θ), got {pose!r}")
        self.streams = Streams(dt)
        self._time = 0.0
        self._z = self.world.ground(self.wheel_positions(self.pose[None])[0])[0]
        self._rays = self.camera.rays()

    def wheel_positions(self, poses: np.ndarray) -> np.ndarray:
        """(n, 6, 2) world positions of the wheels for poses (n, 3)."""
        off = self.geometry.wheel_offsets
        c, s = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
        x = poses[:, :1] + c * off[:, 0] - s * off[:, 1]
        y = poses[:, 1:2] + s * off[:, 0] + c * off[:, 1]
        return np.stack([x, y], axis=-1)

    def drive(self, v: float, omega: float, duration: float) -> None:
        """Move with constant (v, ω) for ``duration`` seconds, recording the sensors every dt."""
        dt = self.streams.dt
        n = int(round(duration / dt))
        if n <= 0:
            return
        k = np.arange(1, n + 1) * dt
        x0, y0, th0 = self.pose
        th = th0 + omega * k
        if abs(omega) > 1e-9:
            x = x0 + v / omega * (np.sin(th) - np.sin(th0))
            y = y0 - v / omega * (np.cos(th) - np.cos(th0))
        else:
            x = x0 + v * k * np.cos(th0)
            y = y0 + v * k * np.sin(th0)
        poses = np.stack([x, y, th], axis=1)
        wheels = self.wheel_positions(poses)
        h, tau = self.world.ground(wheels.reshape(-1, 2))
        h, tau = h.reshape(n, 6), tau.reshape(n, 6)
        z = np.empty((n, 6))
        zc = self._z
        gain = dt / (tau + dt)  # first-order lag of the compliant layer; 1 on rigid ground
        for i in range(n):
            zc = zc + gain[i] * (h[i] - zc)
            z[i] = zc
        self._z = zc
        g = self.geometry
        L = g.front_to_middle + g.middle_to_back
        pitch_l = (z[:, 0] - z[:, 2]) / L
        pitch_r = (z[:, 3] - z[:, 5]) / L
        pitch = (pitch_l + pitch_r) / 2  # the differential averages the two rockers
        pivot_l = (z[:, 0] + 2 * z[:, 1] + z[:, 2]) / 4
        pivot_r = (z[:, 3] + 2 * z[:, 4] + z[:, 5]) / 4
        roll = (pivot_l - pivot_r) / (2 * g.half_track)
        nz = self.noise
        euler = np.stack([roll, pitch, th], axis=1) + nz.imu_sigma * self.rng.standard_normal((n, 3))
        d1, d2 = g.front_to_middle, g.middle_to_back
        mr = np.stack([np.arctan((z[:, 0] - z[:, 1]) / d1) - pitch_l, np.arctan((z[:, 1] - z[:, 2]) / d2) - pitch_l,
                       np.arctan((z[:, 3] - z[:, 4]) / d1) - pitch_r, np.arctan((z[:, 4] - z[:, 5]) / d2) - pitch_r],
                      axis=1)
        mr = mr + nz.mr_sigma * self.rng.standard_normal(mr.shape)
        st = self.streams
        st.t.append(self._time + k)
        st.pose.append(poses)
        st.wheels.append(wheels)
        st.euler.append(euler)
        st.mr.append(mr)
        self._time += n * dt
        self.pose = poses[-1].copy()

    @property
    def n_samples(self) -> int:
        return sum(len(t) for t in self.streams.t)

    def ground_points(self) -> np.ndarray:
        """(H·W, 2) world points imaged by each pixel (NaN above the horizon)."""
        cam = self.camera
        ray = self._rays
        s = np.where(ray[:, 2] < 0, -cam.mount_height / np.minimum(ray[:, 2], -1e-12), np.nan)
        fwd = cam.mount_forward + s * ray[:, 0]
        left = s * ray[:, 1]
        x0, y0, th = self.pose
        c, sn = np.cos(th), np.sin(th)
        return np.stack([x0 + c * fwd - sn * left, y0 + sn * fwd + c * left], axis=1)

    def take_image(self) -> tuple[np.ndarray, np.ndarray]:
        """An RGB image (H, W, 3) in [0, 1] and the ground point (H·W, 2) of every pixel."""
        cam, nz = self.camera, self.noise
        pts = self.ground_points()
        ok = np.isfinite(pts[:, 0])
        rgb = np.zeros((len(pts), 3))
        rgb[ok] = self.world.reflectance(pts[ok])
        light = self.rng.uniform(*nz.illumination) * (1 + nz.colour_cast * self.rng.standard_normal(3))
        img = rgb * light + nz.pixel_sigma * self.rng.standard_normal(rgb.shape)
        img = np.round(np.clip(img, 0.0, 1.0) * 255) / 255
        return img.reshape(cam.height, cam.width, 3), pts
