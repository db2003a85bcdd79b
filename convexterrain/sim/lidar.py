"""A rotating multi-beam lidar ray-cast against a :class:`~.lidar_scene.Scene` (PU paper Sec. V).

The sensor is a Velodyne-like spinning head: ``n_beams`` lasers spread over the vertical
field of view (default 32 beams from −30.67° to +10.67°, the HDL-32E), ``n_azimuth`` firings
per revolution over 360°, range limited to ``max_range`` (the paper's 20 m). Each ray is
marched through the scene in steps of ``step`` metres of horizontal distance, all rays at
once (:func:`cast_scan`), until it meets

* the ground (the crossing is interpolated linearly between the two samples around it),
* a rigid column (its top, interpolated like the ground, or its side), or
* vegetation: inside the porous layer the optical depth ∫ β dt grows; the ray returns where
  it reaches an Exp(1) draw of its own (Beer–Lambert attenuation).

The returned range gets Gaussian noise ``range_sigma`` (2 cm, the HDL-32E's specification)
along the ray. Remission is the hit surface's reflectance times the cosine of the incidence
(Lambertian; vegetation and sides of columns: reflectance times the horizontal share of the
ray), with a multiplicative speckle ``remission_sigma``, clipped to [0, 1]. Returns closer
than ``min_range`` (the robot's own body) are dropped. The sensor pose is known exactly: the
scans are registered, as with the paper's Applanix system.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DataError
from .lidar_scene import Scene


@dataclass(frozen=True)
class Lidar:
    """Spinning multi-beam lidar; see the module docstring."""

    n_beams: int = 32
    fov_deg: tuple[float, float] = (-30.67, 10.67)
    n_azimuth: int = 1024
    max_range: float = 20.0
    min_range: float = 1.0
    range_sigma: float = 0.02
    remission_sigma: float = 0.05
    step: float = 0.1

    def __post_init__(self) -> None:
        if self.n_beams < 1 or self.n_azimuth < 1:
            raise DataError(f"Lidar needs n_beams >= 1 and n_azimuth >= 1, got {self.n_beams}, {self.n_azimuth}")
        if not 0 <= self.min_range < self.max_range or self.step <= 0:
            raise DataError(f"Lidar ranges must satisfy 0 <= min_range < max_range and step > 0, got "
                            f"{self.min_range}, {self.max_range}, {self.step}")

    def elevations(self) -> np.ndarray:
        """Beam elevation angles (radians), lowest first."""
        return np.radians(np.linspace(self.fov_deg[0], self.fov_deg[1], self.n_beams))

    def azimuths(self, yaw: float = 0.0, offset: float = 0.0) -> np.ndarray:
        """World-frame azimuths (radians) of one revolution; ``offset`` in firing intervals."""
        return yaw + 2 * np.pi * (np.arange(self.n_azimuth) + offset) / self.n_azimuth

    def scan(self, scene: Scene, origin: np.ndarray, rng: np.random.Generator, yaw: float = 0.0,
             offset: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """One revolution from ``origin``; return world points (M, 3) and remissions (M,)."""
        origin = np.asarray(origin, dtype=float)
        el, az = self.elevations(), self.azimuths(yaw, offset)
        t, kind, refl = cast_scan(scene, origin, el, az, self.max_range, self.step, rng)
        d = np.stack(np.broadcast_arrays(np.cos(el)[:, None] * np.cos(az)[None, :],
                                         np.cos(el)[:, None] * np.sin(az)[None, :], np.sin(el)[:, None]), axis=-1)
        hit = np.isfinite(t)
        t = t[hit] + self.range_sigma * rng.standard_normal(int(hit.sum()))
        keep = (t >= self.min_range) & (t <= self.max_range)
        d = d[hit][keep]
        pts = origin + t[keep, None] * d
        cos_inc = np.where(kind[hit][keep] == 0, _ground_cos(scene, pts, d), np.hypot(d[:, 0], d[:, 1]))
        rem = refl[hit][keep] * cos_inc * (1 + self.remission_sigma * rng.standard_normal(pts.shape[0]))
        return pts, np.clip(rem, 0.0, 1.0)


def _ground_cos(scene: Scene, pts: np.ndarray, d: np.ndarray) -> np.ndarray:
    # Incidence on the ground and on tops of columns: |d · n| with the ground normal's
    # z component (the horizontal components are small for everything but curbs and steps).
    i, j = _pixel(scene, pts[:, 0], pts[:, 1])
    return np.abs(d[:, 2]) * scene.ground_normal_z[i, j]


def _pixel(scene: Scene, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    nx, ny = scene.shape
    i = np.clip(((x - scene.origin[0]) / scene.res).astype(np.int64), 0, nx - 1)
    j = np.clip(((y - scene.origin[1]) / scene.res).astype(np.int64), 0, ny - 1)
    return i, j


def cast_scan(scene: Scene, origin: np.ndarray, elevations: np.ndarray, azimuths: np.ndarray, max_range: float,
              step: float, rng: np.random.Generator, beam_block: int = 4) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """First returns of a levelled spinning head: rays at every (elevation, azimuth).

    The head is level, so the beams of one azimuth share their horizontal path: the scene
    is sampled once per azimuth every ``step`` metres of horizontal distance ρ, and beam
    ``b`` is at height ``z0 + ρ tan(el_b)`` over the same pixels. (Pitch and roll of the
    chassis are not modelled; the sites' slopes are a few degrees.)

    Returns
    -------
    t : ndarray (B, A)
        Range along the ray (``inf``: no return within ``max_range`` or the scene).
    kind : ndarray of int (B, A)
        0 ground or top of a column, 1 side of a column, 2 vegetation.
    reflectance : ndarray (B, A)
    """
    el = np.asarray(elevations, dtype=float)
    az = np.asarray(azimuths, dtype=float)
    n_b, n_a = el.size, az.size
    n_k = int(np.ceil(max_range / step)) + 1
    jitter = rng.uniform(0, 1, n_a) * step  # de-aliases the sampling lattice across azimuths
    rho = jitter[:, None] + step * np.arange(n_k)[None, :]  # (A, K) horizontal distance
    x = origin[0] + rho * np.cos(az)[:, None]
    y = origin[1] + rho * np.sin(az)[:, None]
    xmin, xmax, ymin, ymax = scene.extent
    inside = np.cumprod((x >= xmin) & (x < xmax) & (y >= ymin) & (y < ymax), axis=1).astype(bool)
    i, j = _pixel(scene, x, y)
    pix = i * scene.shape[1] + j
    gz, sz, vz, bz = np.moveaxis(scene.layers[pix], -1, 0)  # (A, K) each
    t_out = np.full((n_b, n_a), np.inf)
    kind_out = np.zeros((n_b, n_a), dtype=np.int64)
    refl_out = np.zeros((n_b, n_a))
    # A beam can only hit while it is between the lowest ground and the highest top of the
    # pixels it passes over: march each block of beams no further than that.
    lo, hi = float(gz.min()), float((gz + np.maximum(sz, vz)).max())
    tan_all = np.tan(el)
    with np.errstate(divide="ignore"):
        rho_end = np.where(tan_all < 0, (origin[2] - lo) / -tan_all,
                           np.where(tan_all > 0, (hi - origin[2]) / tan_all, np.inf))
    for b0 in range(0, n_b, beam_block):
        e = el[b0: b0 + beam_block]
        nk = int(min(n_k, np.ceil(rho_end[b0: b0 + beam_block].max() / step) + 2))
        tan_e, cos_e = np.tan(e)[:, None, None], np.cos(e)[:, None, None]
        r_, g_, s_, v_, b_ = rho[:, :nk], gz[:, :nk], sz[:, :nk], vz[:, :nk], bz[:, :nk]
        h = origin[2] + r_[None] * tan_e - g_[None]  # (b, A, K) height above the ground
        live = inside[None, :, :nk] & (r_[None] <= max_range * cos_e)
        hit_ground = live & (h <= 0)
        hit_solid = live & (s_[None] > 0) & (h <= s_[None])
        in_veg = live & (v_[None] > 0) & (h > 0) & (h <= v_[None])
        # Beer–Lambert: optical depth along the 3-D ray (step / cos el per sample).
        depth = np.cumsum(np.where(in_veg, b_[None] * (step / cos_e), 0.0), axis=2)
        tau = rng.exponential(size=(e.size, n_a, 1))
        hit_veg = in_veg & (depth >= tau)
        hit = hit_ground | hit_solid | hit_veg
        any_hit = hit.any(axis=2)
        bb, aa = np.nonzero(any_hit)
        kk = np.argmax(hit, axis=2)[bb, aa]
        is_ground = hit_ground[bb, aa, kk]
        is_solid = hit_solid[bb, aa, kk] & ~is_ground
        is_veg = ~is_ground & ~is_solid
        tb, cb = tan_e[bb, 0, 0], cos_e[bb, 0, 0]
        # Ground or column top: crossing of the segment from the previous sample with this
        # pixel's surface; a column entered below its top was entered through its side, half
        # a step back.
        hb = h[bb, aa, kk] - np.where(is_solid, sz[aa, kk], 0.0)
        ha = hb - step * tb
        side = is_solid & (ha <= 0)
        frac = np.where(ha > 0, ha / np.maximum(ha - hb, 1e-12), 1.0)
        back = np.where(side, 0.5, 1.0 - np.clip(frac, 0.0, 1.0))
        # Vegetation: where the optical depth crossed tau within the last step.
        inc = bz[aa, kk] * step / cb
        over = depth[bb, aa, kk] - tau[bb, aa, 0]
        back_veg = np.clip(over / np.maximum(inc, 1e-12), 0.0, 1.0)
        # The sampled optical depth is piecewise constant over a step: keep the return inside
        # the layer (a descending ray entered it at most depth-below-top / drop-per-step back).
        below_top = vz[aa, kk] - h[bb, aa, kk]
        with np.errstate(divide="ignore"):
            back_veg = np.where(tb < 0, np.minimum(back_veg, below_top / (step * -tb)), back_veg)
        back = np.where(is_veg, back_veg, back)
        t_out[b0 + bb, aa] = (rho[aa, kk] - back * step) / cb
        kind_out[b0 + bb, aa] = np.where(is_veg, 2, np.where(side, 1, 0))
        p = pix[aa, kk]
        refl_out[b0 + bb, aa] = np.where(is_veg, scene.veg_refl.ravel()[p],
                                         np.where(is_solid, scene.solid_refl.ravel()[p], scene.ground_refl.ravel()[p]))
    return t_out, kind_out, refl_out
