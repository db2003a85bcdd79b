"""The expert operator: perceives the ground ahead and chooses linear and angular velocity.

The TRAL demonstrations are an expert's controls, driving "in straight lines as quickly as
possible while maintaining safety" (Sec. V-A): slowly on rough ground, avoiding jerks on
pebbles, detouring around rocks. The simulated expert never sees the terrain label. It
looks at the heightfield ahead (what a person sees), feels the slip (watching the robot
lag behind its wheels) and decides like a careful person:

* **ride comfort**: the vertical acceleration of a wheel on a profile is ≈ ``v² h''``, so
  the expert keeps ``v ≤ sqrt(a_comfort / κ)`` with κ the RMS curvature of the wheel
  tracks ahead (the relief resolved at a few centimetres);
* **obstacles**: protrusions above the local ground higher than ``OBSTACLE_HEIGHT`` in the
  robot's corridor are detoured: the expert picks the lateral position whose corridor is
  clearest (deviating from the line costs), commits to it until the obstacle is behind,
  steers there by pure pursuit and slows down while an obstacle is near or the robot turns;
* **soft ground and slip**: slower on ground that looks soft (the sinkage map, seen with
  perceptual error) and when the robot slips, slower on grades;
* **smoothness**: the speed target is low-pass filtered; the filter is slow on uniformly
  rough ground (no jerks, Sec. V-A "pebble") and fast when an obstacle demands a reaction;
* **human noise**: a reaction lag (the decision acts 0.2–0.35 s later), 1/f noise on both
  controls, and a per-run driving style (speed preference, comfort tolerance).

Not modelled: planning beyond 2.5 m, learning within a run, fatigue, joystick dead zones.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from .heightfield import Heightfield, smoothed
from .vehicle import TRACK, WHEEL_RADIUS

V_MAX = 1.5  # m/s, the expert's cruising speed on easy ground (Jackal top speed 2.0 m/s)
W_MAX = 1.2  # rad/s
A_COMFORT = 4.0  # m/s², tolerated vertical acceleration at the wheels
OBSTACLE_HEIGHT = 0.04  # m; higher protrusions are avoided (Jackal ground clearance 6.5 cm)
LOOK = np.arange(0.4, 2.51, 0.05)  # m ahead the expert inspects for obstacles
TRACK_LOOK = np.arange(0.4, 2.0, 0.02)  # m ahead the expert judges the ride along the wheel tracks
LATERAL = np.linspace(-1.0, 1.0, 11)  # m, candidate detour offsets
ARC = np.linspace(-WHEEL_RADIUS, WHEEL_RADIUS, 7)
ARC_DROP = WHEEL_RADIUS - np.sqrt(WHEEL_RADIUS ** 2 - ARC ** 2)
PURSUIT = 2.0  # m, pure-pursuit look-ahead (long enough for a well-damped loop despite the lag)
PERCEIVE_EVERY = 2  # control periods between two looks at the ground (25 Hz)


def pink_noise(rng: np.random.Generator, n: int, rate_hz: float, f_min: float = 0.05) -> np.ndarray:
    """Unit-variance noise with a 1/f power spectrum above ``f_min`` (the drift of a human hand)."""
    spec = np.fft.rfft(rng.standard_normal(n))
    f = np.fft.rfftfreq(n, 1.0 / rate_hz)
    spec *= 1.0 / np.sqrt(np.maximum(f, f_min))
    spec[0] = 0.0
    x = np.fft.irfft(spec, n)
    return x / (x.std() + 1e-12)


def hand(rng: np.random.Generator, n: int, rate_hz: float, bandwidth_hz: float = 2.0) -> np.ndarray:
    """1/f noise through the hand's motor bandwidth (first-order low-pass), unit variance."""
    x = pink_noise(rng, n, rate_hz)
    a = 1.0 - math.exp(-2 * math.pi * bandwidth_hz / rate_hz)
    y = np.empty_like(x)
    acc = 0.0
    for i, xi in enumerate(x):
        acc += a * (xi - acc)
        y[i] = acc
    return y / (y.std() + 1e-12)


@dataclass(frozen=True)
class Percept:
    """What the expert takes in at one instant (besides the corridors, see :meth:`Expert.perceive`)."""

    curvature: float  # RMS h'' of the wheel envelopes of the tracks ahead (1/m)
    softness: float  # perceived sinkage ahead (m)
    grade: float  # mean uphill angle ahead (rad)


class Expert:
    """A careful human operator (see the module docstring).

    Parameters
    ----------
    hf : Heightfield
        The ground the expert sees.
    rng : numpy.random.Generator
        The person's style and noise for this run.
    duration : float
        Run length (s), for the noise sequences.
    rate_hz : float
        Control (joystick) rate.
    """

    def __init__(self, hf: Heightfield, rng: np.random.Generator, duration: float, rate_hz: float = 50.0):
        self.hf = hf
        self.dt = 1.0 / rate_hz
        # Relief as the eye resolves it (about a centimetre), and the local ground level around it.
        # For the ride the expert judges the load-bearing ground: a person knows grass blades
        # and leaf litter give way under a wheel.
        self.h_eye = smoothed(hf.height, 0.01, hf.cell)
        self.h_ride = smoothed(hf.support, 0.01, hf.cell)
        self.h_ref = smoothed(hf.height, 0.35, hf.cell)
        self.v_pref = V_MAX * rng.uniform(0.9, 1.1)
        self.comfort = A_COMFORT * rng.uniform(0.8, 1.25)
        self.softness_bias = math.exp(0.2 * rng.standard_normal())
        lag = rng.uniform(0.2, 0.35)
        n = int(duration * rate_hz) + 10
        self.noise_v = hand(rng, n, rate_hz)
        self.noise_w = hand(rng, n, rate_hz)
        self.noise_soft = rng.standard_normal(n)
        self.delay = deque([(0.0, 0.0, 0.5)] * max(1, round(lag * rate_hz)))
        self.v_cmd = 0.0
        self.w_cmd = 0.0
        self.v_smooth = 0.0
        self.k = 0
        self.percept: Percept | None = None
        self.corridors: tuple = ()
        self.detour: tuple[float, float, float] | None = None  # (world y, until x, its obstacle height)

    def perceive(self, x: float, y: float, yaw: float) -> Percept:
        """Inspect the ground ahead of the pose ``(x, y, yaw)``."""
        hf = self.hf
        c, s = math.cos(yaw), math.sin(yaw)
        # Wheel tracks ahead: curvature of the profile (second difference over 5 cm).
        tracks = np.array([-0.5 * TRACK, 0.5 * TRACK])
        px = x + TRACK_LOOK[None, :] * c - tracks[:, None] * s
        py = y + TRACK_LOOK[None, :] * s + tracks[:, None] * c
        # The expert anticipates what a wheel will do: it bridges pits and climbs bumps, so
        # the profile it judges is the wheel envelope of the ground.
        prof = (hf.sample(self.h_ride, px[..., None] + ARC[None, None, :] * c, py[..., None] + ARC[None, None, :] * s)
                - ARC_DROP).max(axis=-1)
        d2 = np.diff(prof, 2, axis=1) / 0.02 ** 2
        curvature = float(np.sqrt(np.mean(d2 * d2)))
        # Corridors along the driving direction (world x) at candidate lateral positions
        # y + LATERAL: the highest protrusion over the local ground in each, and where it is.
        half = 0.5 * TRACK + 0.08
        lat = np.linspace(-half, half, 7)
        qy = np.broadcast_to((y + LATERAL)[:, None, None] + lat[None, :, None], (LATERAL.size, lat.size, LOOK.size))
        qx = np.broadcast_to(x + LOOK[None, None, :], qy.shape)
        prot = hf.sample(self.h_eye, qx, qy) - hf.sample(self.h_ref, qx, qy)
        per_dist = prot.max(axis=1)  # (candidate, look)
        blocked = per_dist > OBSTACLE_HEIGHT
        first = np.where(blocked.any(axis=1), LOOK[np.argmax(blocked, axis=1)], np.inf)
        last = np.where(blocked.any(axis=1), LOOK[LOOK.size - 1 - np.argmax(blocked[:, ::-1], axis=1)], -np.inf)
        self.corridors = (y + LATERAL, per_dist.max(axis=1), first, last)
        soft = float(hf.sample(hf.sinkage, px, py).mean())
        near = self.hf.sample(self.h_ref, x + np.array([0.0, 1.0]) * c, y + np.array([0.0, 1.0]) * s)
        grade = math.atan(float(near[1] - near[0]))
        return Percept(curvature, soft, grade)

    def plan(self, x: float, y: float) -> tuple[float, float, float]:
        """Choose the lateral position to drive at (world y) from the corridors.

        Returns ``(target_y, obstacle, obstacle_dist)``: the obstacle height and distance in
        the corridor the robot is in now (0 and inf when it is clear). A person commits to
        passing an obstacle on one side: the detour is kept until the obstacle is behind.
        """
        ys, worst, first, last = self.corridors
        here = int(np.argmin(np.abs(ys - y)))
        line = int(np.argmin(np.abs(ys)))
        if self.detour is not None and x > self.detour[1]:
            self.detour = None  # passed: head back to the line
        target = 0.0 if self.detour is None else self.detour[0]
        planned = int(np.argmin(np.abs(ys - target)))
        if worst[planned] > OBSTACLE_HEIGHT or (self.detour is None and worst[here] > OBSTACLE_HEIGHT):
            # Prefer clear corridors near the line and near the robot.
            cost = (np.maximum(worst - OBSTACLE_HEIGHT, 0.0) * 20.0 + 0.3 * np.abs(ys) + 0.2 * np.abs(ys - y))
            best = int(np.argmin(cost))
            blocking = max(last[planned], last[here])
            self.detour = (float(ys[best]), x + (blocking if np.isfinite(blocking) else 1.0) + 0.5, float(worst[best]))
            target = self.detour[0]
        elif self.detour is None and worst[line] <= OBSTACLE_HEIGHT:
            target = 0.0
        obstacle = float(worst[here]) if worst[here] > OBSTACLE_HEIGHT else 0.0
        dist = float(first[here]) if obstacle else math.inf
        return target, obstacle, dist

    def step(self, x: float, y: float, yaw: float, slip_felt: float) -> tuple[float, float]:
        """One control period: returns the commanded ``(linear, angular)`` velocity."""
        if self.k % PERCEIVE_EVERY == 0 or self.percept is None:
            self.percept = self.perceive(x, y, yaw)
        p = self.percept
        target_y, obstacle, obstacle_dist = self.plan(x, y)
        k = min(self.k, self.noise_v.shape[0] - 1)
        self.k += 1
        v = self.v_pref
        v = min(v, math.sqrt(self.comfort / max(p.curvature, 1e-6)))
        best_obstacle = self.detour[2] if self.detour is not None else 0.0
        obstacle_near = obstacle > 0 or self.detour is not None
        if obstacle > 0:
            # Close to an obstacle in the way: slow down to have time to steer around it.
            v = min(v, 0.2 + 0.25 * max(obstacle_dist - 0.4, 0.0))
        if best_obstacle > OBSTACLE_HEIGHT:
            # No clear corridor: crawl over the smallest obstacle.
            v = min(v, 0.25 + 0.2 * max(0.0, 0.12 - best_obstacle) / 0.12)
        soft = p.softness * self.softness_bias * (1.0 + 0.1 * self.noise_soft[k])
        v = min(v, self.v_pref / (1.0 + max(soft, 0.0) / 0.04))
        v = min(v, self.v_pref * max(0.3, 1.0 - 2.0 * slip_felt))
        v = min(v, self.v_pref * max(0.4, 1.0 - 2.0 * abs(p.grade)))
        # Pure pursuit towards the point at the target lateral position L ahead (the arc through
        # it has curvature 2 lateral / L²; yaw rate = speed x curvature). Shorter look-ahead
        # while detouring (the expert is slow then), longer on the line for a calm loop.
        speed = max(self.v_smooth, 0.2)
        look = max(1.0, 1.3 * speed) if self.detour is not None else PURSUIT
        lateral = -look * math.sin(yaw) + (target_y - y) * math.cos(yaw)
        w = float(np.clip(speed * 2.0 * lateral / look ** 2, -W_MAX, W_MAX))
        v = min(v, self.v_pref * (1.0 - 0.5 * abs(w) / W_MAX))
        # Smoothness: slow filter on uniformly rough ground, quick when an obstacle demands it.
        rough = min(1.0, p.curvature / 15.0)
        tau = 0.3 if obstacle_near else 0.4 + 2.0 * rough
        self.delay.append((v, w, tau))
        v_t, w_t, tau = self.delay.popleft()
        self.v_smooth += (v_t - self.v_smooth) * min(1.0, self.dt / tau)
        self.w_cmd += (w_t - self.w_cmd) * min(1.0, self.dt / 0.15)
        # On uniformly rough ground the expert also handles the stick more gently.
        gentle = 1.0 if obstacle_near else 1.0 - 0.5 * rough
        self.v_cmd = max(0.0, self.v_smooth * (1.0 + 0.04 * gentle * self.noise_v[k]))
        w_out = self.w_cmd + 0.03 * self.noise_w[k]
        return self.v_cmd, float(np.clip(w_out, -W_MAX, W_MAX))
