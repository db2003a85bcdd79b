"""A flat world of terrain patches for the RTILE rover (Krebs et al. 2010, Secs. 3.1 and 4).

Each terrain has an appearance (an albedo with a texture), a softness (the time constant of
a compliant layer between wheel and ground) and a geometry (micro-asperities that make the
shocks of metallic wheels, wooden sticks under a carpet, natural undulation). The world is
"globally flat" (Sec. 3.1): heights are millimetres to centimetres. Everything is a
deterministic function of position given the world's seed, so the same ground gives the same
readings when it is crossed again. The learner never sees the terrain names or ids: only the
rover's sensors read the world.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DataError


@dataclass(frozen=True)
class RoverTerrain:
    """Physical description of one terrain.

    Parameters
    ----------
    name : str
    albedo : (float, float, float)
        Mean RGB reflectance in [0, 1].
    texture : float
        Relative standard deviation of the reflectance (spatial texture).
    texture_scale : float
        Wavelength of the texture in metres.
    micro_rms : float
        RMS height (m) of the asperities met by the metallic wheels (wavelengths 1.5–6 cm).
    soil_tau : float
        Time constant (s) of the compliant layer: the wheel follows the ground through a
        first-order lag, so a soft soil filters the shocks (0: rigid).
    undulation_rms, undulation_scale : float
        RMS height (m) and wavelength (m) of natural, smooth undulation.
    stick_spacing, stick_height, stick_length : float
        Wooden sticks under a carpet, across the x direction (Sec. 4.1.1); 0 spacing: none.
    """

    name: str
    albedo: tuple[float, float, float]
    texture: float = 0.05
    texture_scale: float = 0.1
    micro_rms: float = 4e-4
    soil_tau: float = 0.0
    undulation_rms: float = 0.0
    undulation_scale: float = 0.5
    stick_spacing: float = 0.0
    stick_height: float = 0.024
    stick_length: float = 0.04


#: Terrains of Tests 1 and 3 (indoor: concrete, carpets with 1 or 3 layers, sticks) and Test 4
#: (asphalt, grass). Values are ordinary magnitudes chosen from the descriptions of Sec. 4,
#: written before any run of the learner.
ROVER_TERRAINS: dict[str, RoverTerrain] = {
    "concrete": RoverTerrain("concrete", (0.60, 0.58, 0.55), texture=0.04, micro_rms=4e-4, soil_tau=0.0),
    "grass_carpet": RoverTerrain("grass_carpet", (0.24, 0.52, 0.20), texture=0.06, micro_rms=4e-4, soil_tau=0.08),
    "grass_carpet_3": RoverTerrain("grass_carpet_3", (0.24, 0.52, 0.20), texture=0.06, micro_rms=4e-4,
                                   soil_tau=0.25),
    "brown_carpet_sticks": RoverTerrain("brown_carpet_sticks", (0.45, 0.31, 0.19), texture=0.06, micro_rms=4e-4,
                                        soil_tau=0.08, stick_spacing=0.70),
    "asphalt": RoverTerrain("asphalt", (0.32, 0.32, 0.33), texture=0.12, texture_scale=0.03, micro_rms=7e-4),
    "grass": RoverTerrain("grass", (0.20, 0.42, 0.11), texture=0.22, texture_scale=0.15, micro_rms=6e-4,
                          soil_tau=0.15, undulation_rms=4e-3, undulation_scale=0.6),
}


def _waves(rng: np.random.Generator, n: int, lam_lo: float, lam_hi: float):
    """Random plane waves with wavelengths log-uniform in [lam_lo, lam_hi], unit total RMS."""
    lam = np.exp(rng.uniform(np.log(lam_lo), np.log(lam_hi), n))
    ang = rng.uniform(0, 2 * np.pi, n)
    k = 2 * np.pi / lam
    kv = np.stack([k * np.cos(ang), k * np.sin(ang)], axis=1)
    phase = rng.uniform(0, 2 * np.pi, n)
    amp = np.full(n, np.sqrt(2.0 / n))
    return kv, phase, amp


def _eval_waves(waves, xy: np.ndarray) -> np.ndarray:
    kv, phase, amp = waves
    return np.cos(xy @ kv.T + phase) @ amp


class RoverWorld:
    """Rectangular terrain patches over a background terrain.

    Parameters
    ----------
    background : str or RoverTerrain
    patches : list of (terrain, (x0, x1, y0, y1))
        Axis-aligned rectangles in metres; later patches cover earlier ones.
    seed : int or SeedSequence
        Seed of the ground's texture and asperities.
    """

    def __init__(self, background, patches=(), seed: int | np.random.SeedSequence = 0):
        self.terrains: list[RoverTerrain] = []
        self._bg = self._add(background)
        self._patches = []
        for t, rect in patches:
            x0, x1, y0, y1 = map(float, rect)
            if not (x1 > x0 and y1 > y0):
                raise DataError(f"patch rectangle must have x1 > x0 and y1 > y0, got {rect}")
            self._patches.append((self._add(t), (x0, x1, y0, y1)))
        rng = np.random.default_rng(seed)
        self._micro = [_waves(rng, 48, 0.015, 0.06) for _ in self.terrains]
        self._undul = [_waves(rng, 16, 0.5 * t.undulation_scale, 2 * t.undulation_scale) for t in self.terrains]
        self._tex = [[_waves(rng, 12 if c == 0 else 6, 0.3 * t.texture_scale, 3 * t.texture_scale)
                      for c in range(4)] for t in self.terrains]
        self._stick_phase = rng.uniform(0, 1, len(self.terrains))

    def _add(self, t) -> int:
        if isinstance(t, str):
            if t not in ROVER_TERRAINS:
                raise DataError(f"unknown rover terrain {t!r}; known: {sorted(ROVER_TERRAINS)}")
            t = ROVER_TERRAINS[t]
        if t not in self.terrains:
            self.terrains.append(t)
        return self.terrains.index(t)

    def terrain_id(self, xy) -> np.ndarray:
        """Index into :attr:`terrains` at points (n, 2). For the simulator and the reports only."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        out = np.full(len(xy), self._bg, dtype=int)
        for tid, (x0, x1, y0, y1) in self._patches:
            inside = (xy[:, 0] >= x0) & (xy[:, 0] < x1) & (xy[:, 1] >= y0) & (xy[:, 1] < y1)
            out[inside] = tid
        return out

    def reflectance(self, xy) -> np.ndarray:
        """RGB reflectance at ground points (n, 2): albedo × (1 + texture), a common and a
        per-channel component so the texture varies both brightness and hue a little."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        tid = self.terrain_id(xy)
        out = np.empty((len(xy), 3))
        for k in np.unique(tid):
            m = tid == k
            t = self.terrains[k]
            tex = self._tex[k]
            common = _eval_waves(tex[0], xy[m])
            for c in range(3):
                own = _eval_waves(tex[c + 1], xy[m])
                out[m, c] = t.albedo[c] * (1 + t.texture * (0.8 * common + 0.45 * own))
        return np.clip(out, 0.0, 1.0)

    def ground(self, xy) -> tuple[np.ndarray, np.ndarray]:
        """(height in m, soil time constant in s) at points (n, 2), as a wheel of radius R meets them.

        Sticks are seen through the wheel's envelope: a wheel of radius 0.098 m starts to
        climb a stick before its centre is above it.
        """
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        tid = self.terrain_id(xy)
        h = np.zeros(len(xy))
        tau = np.zeros(len(xy))
        R = 0.098
        for k in np.unique(tid):
            m = tid == k
            t = self.terrains[k]
            p = xy[m]
            z = t.micro_rms * _eval_waves(self._micro[k], p)
            if t.undulation_rms > 0:
                z = z + t.undulation_rms * _eval_waves(self._undul[k], p)
            if t.stick_spacing > 0:
                u = (p[:, 0] / t.stick_spacing + self._stick_phase[k]) % 1.0
                dist = np.abs(u - 0.5) * t.stick_spacing - t.stick_length / 2  # from the stick's edge
                hs = t.stick_height
                reach = np.sqrt(R**2 - (R - hs) ** 2)
                on_edge = np.sqrt(np.maximum(R**2 - dist**2, 0)) - (R - hs)  # wheel resting on the stick's corner
                climb = np.where(dist <= 0, hs, np.where(dist < reach, on_edge, 0.0))
                z = z + climb
            h[m] = z
            tau[m] = t.soil_tau
        return h, tau
