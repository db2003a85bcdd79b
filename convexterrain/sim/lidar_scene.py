"""Outdoor scenes for the lidar simulator of the PU traversability paper (Sec. V).

A scene is a 2.5-D raster (``res`` metres per pixel, x east, y north, z up) with three layers
per pixel, each with its own near-infrared reflectance (the remission a calibrated lidar
reports for a perpendicular hit):

* **ground**: height ``ground`` and whether the surface is *firm* (paved) or loose (dirt,
  gravel, forest floor, lawn soil);
* **solid**: a rigid column from the ground up to ``solid`` metres (tree trunks, walls,
  bollards, benches, logs, a parked car); rays stop at its top or its side;
* **vegetation**: a porous layer from the ground up to ``veg`` metres with an extinction
  coefficient ``veg_density`` (1/m), either compliant grass or *woody* undergrowth. A ray
  entering it returns where its optical depth reaches an Exp(1) draw (Beer–Lambert), so grass
  gives a spread of returns between the soil and the blade tips.

What is not modelled: tree canopies above the trunks (rays that would hit them are lost
above the trunks' 3 m), overhangs, water, dynamic objects (the paper removes them before
learning). The builders of the two test sites live in :mod:`.lidar_worlds`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from scipy import ndimage

from ..errors import DataError

#: Near-infrared (905 nm) reflectances of the materials, typical of published lidar
#: remission calibrations: dark asphalt, bright chlorophyll-rich vegetation.
REFLECTANCE = {
    "asphalt": 0.10,
    "concrete": 0.32,
    "paving": 0.26,
    "curbstone": 0.38,
    "dirt": 0.22,
    "gravel": 0.30,
    "forest_floor": 0.16,
    "soil": 0.18,
    "grass": 0.52,
    "flowers": 0.75,
    "undergrowth": 0.42,
    "bark": 0.28,
    "wall": 0.45,
    "wood": 0.33,
    "metal": 0.60,
}


@dataclass
class Scene:
    """A raster scene; every layer has shape ``(nx, ny)``, pixel ``(i, j)`` centred at
    ``(x0 + (i + 0.5) res, y0 + (j + 0.5) res)``.

    Attributes
    ----------
    name : str
    res : float
        Pixel side, metres.
    origin : (float, float)
        World coordinates of the raster's lower-left corner.
    ground, ground_refl : ndarray
        Ground height (m) and reflectance.
    firm : ndarray of bool
        Paved (asphalt, concrete, paving, curbstone) rather than loose ground.
    solid, solid_refl : ndarray
        Height of a rigid column above the ground (0: none) and its reflectance.
    veg, veg_density, veg_refl : ndarray
        Vegetation height above the ground (0: none), extinction coefficient (1/m), reflectance.
    woody : ndarray of bool
        Vegetation with woody stems (undergrowth, shrubs) rather than grass.
    routes : dict
        Named lists of way-points ``(x, y)`` an operator is asked to drive through.
    """

    name: str
    res: float
    origin: tuple[float, float]
    ground: np.ndarray
    ground_refl: np.ndarray
    firm: np.ndarray
    solid: np.ndarray
    solid_refl: np.ndarray
    veg: np.ndarray
    veg_density: np.ndarray
    veg_refl: np.ndarray
    woody: np.ndarray
    routes: dict[str, list[tuple[float, float]]] = field(default_factory=dict)

    @property
    def shape(self) -> tuple[int, int]:
        return self.ground.shape

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)`` in metres."""
        nx, ny = self.shape
        x0, y0 = self.origin
        return (x0, x0 + nx * self.res, y0, y0 + ny * self.res)

    # Derived rasters, computed once per scene (a scene is not modified after it is built).
    @cached_property
    def top(self) -> np.ndarray:
        """Highest surface of each pixel (ground + max(solid, vegetation))."""
        return self.ground + np.maximum(self.solid, self.veg)

    @cached_property
    def ground_normal_z(self) -> np.ndarray:
        """z component of the unit ground normal per pixel (for the incidence of a return)."""
        gx, gy = np.gradient(self.ground, self.res)
        return 1.0 / np.sqrt(1.0 + gx * gx + gy * gy)

    @cached_property
    def layers(self) -> np.ndarray:
        """``(nx · ny, 4)``: ground, solid, vegetation height and density, pixel-major (one gather per ray sample)."""
        return np.stack([self.ground, self.solid, self.veg, self.veg_density], axis=-1).reshape(-1, 4)


class Canvas:
    """Mutable builder of a :class:`Scene`: paint materials, heights and objects onto masks."""

    def __init__(self, name: str, size: tuple[float, float], res: float, rng: np.random.Generator):
        if res <= 0 or min(size) <= 0:
            raise DataError(f"scene size {size} and resolution {res} must be positive")
        self.name, self.res, self.rng = name, float(res), rng
        nx, ny = round(size[0] / res), round(size[1] / res)
        self.x = (np.arange(nx) + 0.5) * res
        self.y = (np.arange(ny) + 0.5) * res
        self.X, self.Y = np.meshgrid(self.x, self.y, indexing="ij")
        z = np.zeros((nx, ny))
        self.ground, self.ground_refl = z.copy(), z.copy()
        self.firm = np.zeros((nx, ny), dtype=bool)
        self.solid, self.solid_refl = z.copy(), z.copy()
        self.veg, self.veg_density, self.veg_refl = z.copy(), z.copy(), z.copy()
        self.woody = np.zeros((nx, ny), dtype=bool)
        self.routes: dict[str, list[tuple[float, float]]] = {}
        self._textures: dict[tuple, np.ndarray] = {}

    # Random fields -----------------------------------------------------------------
    def smooth_noise(self, sigma_m: float, amplitude: float) -> np.ndarray:
        """Gaussian-filtered white noise with correlation length ``sigma_m`` and RMS ``amplitude``."""
        f = ndimage.gaussian_filter(self.rng.standard_normal(self.X.shape), sigma_m / self.res, mode="reflect")
        return amplitude * f / max(float(f.std()), 1e-12)

    def texture(self, base: float, rel_sd: float, grain_m: float = 0.3) -> np.ndarray:
        """Reflectance ``base`` with a log-normal spatial texture of relative spread ``rel_sd``.

        One field per (base, spread, grain), drawn on first use: objects of one material
        share it, so painting a thousand trunks costs one filtered noise field, not a thousand.
        """
        key = (base, rel_sd, grain_m)
        if key not in self._textures:
            self._textures[key] = np.clip(base * np.exp(self.smooth_noise(grain_m, rel_sd) - rel_sd**2 / 2),
                                          0.01, 0.99)
        return self._textures[key]

    # Painting -----------------------------------------------------------------------
    def surface(self, mask: np.ndarray, material: str, *, firm: bool, rel_sd: float = 0.08) -> None:
        """Ground material on ``mask`` (reflectance texture, firmness)."""
        self.ground_refl[mask] = self.texture(REFLECTANCE[material], rel_sd)[mask]
        self.firm[mask] = firm

    def vegetation(self, mask: np.ndarray, height: float | np.ndarray, density: float, *, woody: bool,
                   material: str = "grass", flowers: float = 0.0) -> None:
        """A vegetation layer; ``flowers`` is the fraction of the area covered by brighter blossoms."""
        h = np.broadcast_to(np.asarray(height, dtype=float), mask.shape)
        self.veg[mask] = np.maximum(h[mask], 0.0)
        self.veg_density[mask] = density
        refl = self.texture(REFLECTANCE[material], 0.15, grain_m=0.15)
        if flowers > 0:
            f = self.smooth_noise(0.12, 1.0)
            blossom = f > np.quantile(f, 1 - flowers)
            refl = np.where(blossom, self.texture(REFLECTANCE["flowers"], 0.1, 0.1), refl)
        self.veg_refl[mask] = refl[mask]
        self.woody[mask] = woody
        self.solid[mask] = 0.0

    def column(self, mask: np.ndarray, height: float, material: str) -> None:
        """A rigid object from the ground up to ``height`` metres on ``mask``."""
        self.solid[mask] = height
        self.solid_refl[mask] = self.texture(REFLECTANCE[material], 0.1, 0.1)[mask]
        self.veg[mask] = 0.0

    def disc(self, cx: float, cy: float, r: float) -> np.ndarray:
        """Mask of a disc (computed on its bounding window only)."""
        mask = np.zeros(self.X.shape, dtype=bool)
        i0, i1 = (np.clip([int((cx - r) / self.res), int((cx + r) / self.res) + 2], 0, self.X.shape[0]))
        j0, j1 = (np.clip([int((cy - r) / self.res), int((cy + r) / self.res) + 2], 0, self.X.shape[1]))
        xs, ys = self.x[i0:i1, None], self.y[None, j0:j1]
        mask[i0:i1, j0:j1] = (xs - cx) ** 2 + (ys - cy) ** 2 <= r * r
        return mask

    def box(self, x0: float, x1: float, y0: float, y1: float) -> np.ndarray:
        return (self.X >= x0) & (self.X < x1) & (self.Y >= y0) & (self.Y < y1)

    def scene(self) -> Scene:
        return Scene(self.name, self.res, (0.0, 0.0), self.ground, self.ground_refl, self.firm, self.solid,
                     self.solid_refl, self.veg, self.veg_density, self.veg_refl, self.woody, dict(self.routes))
