"""Procedural terrain surfaces: heights, reflectance and ground-mechanics maps on a grid.

A run's ground is a heightfield on a regular grid (world frame: x along the intended
straight line, y to the left, z up, metres). It is the sum of

* a mean slope (a tilted plane) and long-wavelength undulation;
* a fractal surface made by spectral synthesis: white Gaussian noise shaped in the
  Fourier domain to the isotropic power spectrum ``P(k) ∝ (k² + k_c²)^-(1 + H)`` over
  the terrain's wavelength band, scaled to its RMS height;
* discrete stones (pebbles, rocks): randomly oriented, partly buried ellipsoids placed
  on a jittered grid, combined with the ground by a maximum (a stone sits on the ground).

Alongside the heights the grid stores the unshaded reflectance (albedo texture, stones,
debris patches, darkening by wetness), the local static sinkage and the local slip
fluctuation, and for a mixed terrain the weight of the second terrain in each cell.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import scipy.fft

from .terrain import MixedTerrain, Terrain, TerrainParams

CELL = 0.02  # m; fine enough for the 1.6 cm ground footprint of a feature pixel at 2 m
HALF_WIDTH = 3.0  # m either side of the driving line: the camera sees ±2 m, detours add ±1 m
BEHIND = 1.0  # m of ground behind the start (the rear wheels sit there)
AHEAD = 8.0  # m of ground beyond the farthest point the robot can reach (camera look-ahead)


def spectral_noise(rng: np.random.Generator, shape: tuple[int, int], cell: float, amplitude) -> np.ndarray:
    """Zero-mean, unit-variance Gaussian random field with spectrum ``amplitude(k)**2``.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of the white noise.
    shape : (int, int)
        Grid shape (ny, nx).
    cell : float
        Grid spacing (m).
    amplitude : callable
        Spectral amplitude as a function of the radial wavenumber ``k`` (cycles / m).
    """
    ny, nx = shape
    # Single precision: heights of metres to a tenth of a millimetre need no more, and it halves the cost.
    white = rng.standard_normal(shape, dtype=np.float32)
    spec = scipy.fft.rfft2(white, workers=1)
    ky = scipy.fft.fftfreq(ny, d=cell).astype(np.float32)[:, None]
    kx = scipy.fft.rfftfreq(nx, d=cell).astype(np.float32)[None, :]
    k = np.sqrt(kx * kx + ky * ky)
    spec *= amplitude(k).astype(np.float32)
    spec[0, 0] = 0.0
    field = scipy.fft.irfft2(spec, s=shape, workers=1).astype(np.float64)
    sd = field.std()
    return field / sd if sd > 0 else field


def fractal_surface(rng, shape, cell, rms, hurst, corner_wl, min_wl) -> np.ndarray:
    """Fractal (self-affine) heights with Hurst exponent ``hurst`` between two wavelengths, RMS ``rms``."""
    kc, kmax = 1.0 / corner_wl, 1.0 / min_wl

    def amp(k):
        # Height spectrum (k² + kc²)^-(1+H) -> amplitude is its square root; hard cut-off at kmax.
        return (k * k + kc * kc) ** (-(1.0 + hurst) / 2.0) * (k <= kmax)

    return rms * spectral_noise(rng, shape, cell, amp)


def smooth_noise(rng, shape, cell, wavelength) -> np.ndarray:
    """Unit-variance Gaussian field with Gaussian spectrum, correlation length ~``wavelength``."""
    return spectral_noise(rng, shape, cell, lambda k: np.exp(-0.5 * (k * wavelength) ** 2))


def stones(rng, shape, cell, x0, y0, p: TerrainParams):
    """Heights and reflectance factors of discrete stones (max-combined ellipsoid caps).

    Stones are placed on a jittered grid whose spacing is at least twice the largest
    radius, so every grid cell needs only its 3 × 3 stone neighbourhood; denser fields
    use several independent layers.

    Returns
    -------
    height : ndarray (ny, nx)
        Stone heights above the local ground (0 where there is no stone).
    shade : ndarray (ny, nx)
        Per-stone reflectance factor of the covering stone (1 elsewhere).
    """
    ny, nx = shape
    height = np.zeros(shape, dtype=np.float32)
    shade = np.ones(shape, dtype=np.float32)
    if p.stone_density <= 0 or p.stone_height_ratio <= 0:
        return height, shade
    rmin, rmax = p.stone_radius
    b = max(2, int(np.ceil(2.05 * rmax / cell)))  # stone-grid block, in cells
    spacing = b * cell
    occupancy = p.stone_density * spacing * spacing
    layers = max(1, int(np.ceil(occupancy)))
    prob = occupancy / layers
    nby, nbx = -(-ny // b), -(-nx // b)
    # Local coordinates (inside a block) of every cell of a block, relative to its corner.
    off = (np.arange(b) + 0.5) * cell
    for _ in range(layers):
        occ = rng.random((nby, nbx)) < prob
        cx = rng.random((nby, nbx)) * spacing
        cy = rng.random((nby, nbx)) * spacing
        r = np.exp(rng.uniform(np.log(rmin), np.log(rmax), (nby, nbx)))
        hs = np.where(occ, p.stone_height_ratio * r * rng.uniform(0.7, 1.2, (nby, nbx)), 0.0)
        ang = rng.uniform(0, np.pi, (nby, nbx))
        asp = rng.uniform(0.6, 1.0, (nby, nbx))
        tone = np.exp(0.25 * rng.standard_normal((nby, nbx)))
        best = np.zeros((nby, b, nbx, b), dtype=np.float32)
        best_tone = np.ones((nby, b, nbx, b), dtype=np.float32)
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                # Stone of block (I + di, J + dj) seen from block (I, J); np.roll wraps at the edges,
                # which only adds a few wrapped stones at the border of the field.
                def sh(a, di=di, dj=dj):
                    return np.roll(a, (-di, -dj), axis=(0, 1))[:, None, :, None]

                u = off[None, :, None, None] - (sh(cy) + di * spacing)
                v = off[None, None, None, :] - (sh(cx) + dj * spacing)
                ca, sa = np.cos(sh(ang)), np.sin(sh(ang))
                du = (ca * v + sa * u) / sh(r)
                dv = (-sa * v + ca * u) / (sh(r) * sh(asp))
                q = 1.0 - du * du - dv * dv
                z = (sh(hs) * np.sqrt(np.maximum(q, 0.0))).astype(np.float32)
                win = z > best
                best = np.where(win, z, best)
                best_tone = np.where(win, sh(tone).astype(np.float32), best_tone)
        best = best.reshape(nby * b, nbx * b)[:ny, :nx]
        best_tone = best_tone.reshape(nby * b, nbx * b)[:ny, :nx]
        win = best > height
        height = np.where(win, best, height)
        shade = np.where(win, best_tone, shade)
    return height, shade


@dataclass(frozen=True)
class Heightfield:
    """A run's ground on a grid; ``[i, j]`` is the cell at ``(x0 + j * cell, y0 + i * cell)``.

    Attributes
    ----------
    height : float32 (ny, nx)
        Visible surface height (m), what the camera sees.
    support : float32 (ny, nx)
        Height of the load-bearing ground (m): ``height`` minus the compliant cover.
    albedo : float32 (ny, nx, 3)
        Unshaded linear RGB reflectance.
    sinkage : float32 (ny, nx)
        Static wheel sinkage at nominal load (m).
    slip_offset : float32 (ny, nx)
        Additive slip-ratio fluctuation of the ground patch.
    mix : float32 (ny, nx) or None
        Weight of the second terrain of a :class:`MixedTerrain` (None for a pure terrain).
    slope_deg, slope_dir : float
        The run's mean slope magnitude and its downhill-to-uphill direction (rad).
    """

    terrain: Terrain
    cell: float
    x0: float
    y0: float
    height: np.ndarray
    support: np.ndarray
    albedo: np.ndarray
    sinkage: np.ndarray
    slip_offset: np.ndarray
    mix: np.ndarray | None
    slope_deg: float
    slope_dir: float

    @property
    def shape(self) -> tuple[int, int]:
        return self.height.shape

    def to_grid(self, x, y):
        """Continuous grid coordinates (column, row) of world points."""
        return (np.asarray(x) - self.x0) / self.cell, (np.asarray(y) - self.y0) / self.cell

    def sample(self, grid: np.ndarray, x, y) -> np.ndarray:
        """Bilinear interpolation of a grid map at world points (clamped at the border)."""
        gx, gy = self.to_grid(x, y)
        ny, nx = grid.shape[:2]
        gx = np.clip(gx, 0, nx - 1.000001)
        gy = np.clip(gy, 0, ny - 1.000001)
        j, i = gx.astype(np.intp), gy.astype(np.intp)
        fx, fy = gx - j, gy - i
        g = grid
        return ((1 - fy) * ((1 - fx) * g[i, j] + fx * g[i, j + 1])
                + fy * ((1 - fx) * g[i + 1, j] + fx * g[i + 1, j + 1]))

    def param(self, name: str, x, y) -> np.ndarray:
        """A terrain parameter at world points; for a mixture, the mixture weights interpolate it."""
        t = self.terrain
        if isinstance(t, TerrainParams):
            return np.full(np.shape(x), float(getattr(t, name)))
        w = self.sample(self.mix, x, y)
        return (1 - w) * float(getattr(t.a, name)) + w * float(getattr(t.b, name))

    def normals(self) -> np.ndarray:
        """Unit surface normals (ny, nx, 3) from central differences of the heights."""
        gy, gx = np.gradient(self.height.astype(np.float64), self.cell)
        n = np.stack([-gx, -gy, np.ones_like(gx)], axis=-1)
        return (n / np.linalg.norm(n, axis=-1, keepdims=True)).astype(np.float32)

    def radiance(self, light_dir: np.ndarray, intensity: float, ambient: float) -> np.ndarray:
        """Lambertian radiance map (ny, nx, 3): ``albedo * intensity * (ambient + (1 - ambient) max(0, n.l))``.

        Cast shadows and specular reflection are not modelled.
        """
        lam = np.maximum(self.normals() @ np.asarray(light_dir, dtype=np.float32), 0.0)
        shade = intensity * (ambient + (1.0 - ambient) * lam)
        return (self.albedo * shade[..., None]).astype(np.float32)


def _pure_layers(rng, shape, cell, x0, y0, p: TerrainParams):
    """Relief, reflectance, sinkage and slip maps of one pure terrain (no mean slope)."""
    r_fr, r_st, r_tex, r_col, r_deb, r_soft, r_slip, r_cov = rng.spawn(8)
    h = fractal_surface(r_fr, shape, cell, p.rms_height, p.hurst, p.corner_wavelength, p.min_wavelength)
    st_h, st_tone = stones(r_st, shape, cell, x0, y0, p)
    # A stone sits on the ground: its top is the ground plus its height, and covers the ground below.
    bury = 0.2 * p.stone_height_ratio * p.stone_radius[0]
    h = np.maximum(h, h + st_h - bury)
    on_stone = st_h - bury > 0.002
    # Reflectance: log-normal texture around the terrain's wavelength, mostly luminance.
    lum = p.albedo_contrast * fractal_surface(
        r_tex, shape, cell, 1.0, 0.5, 4 * p.texture_wavelength, max(cell, p.texture_wavelength / 3))
    chroma = 0.1 * p.albedo_contrast * smooth_noise(r_col, shape, cell, 0.5)
    base = np.asarray(p.albedo, dtype=np.float64)
    alb = base[None, None, :] * np.exp(lum[..., None] + np.stack([chroma, -chroma, 0.5 * chroma], axis=-1))
    if p.debris_fraction > 0:
        d = smooth_noise(r_deb, shape, cell, 0.12)
        thr = np.quantile(d, 1.0 - p.debris_fraction)
        debris = np.clip((d - thr) / 0.3, 0, 1)[..., None]
        alb = (1 - debris) * alb + debris * np.array([0.55, 0.42, 0.22])[None, None, :]
    stone_col = np.asarray(p.stone_albedo)[None, None, :] * st_tone[..., None]
    alb = np.where(on_stone[..., None], stone_col, alb)
    alb *= 1.0 - 0.45 * p.wetness  # water in the pores darkens the surface
    sink = p.sinkage * np.maximum(0.0, 1.0 + p.softness_variation * smooth_noise(r_soft, shape, cell, 0.6))
    # A rock does not yield; what a wheel feels is averaged over its contact patch (~3 cm).
    sink = smoothed(np.where(on_stone & (st_h > 0.03), 0.0, sink), 0.03, cell)
    slip = p.slip_noise * smooth_noise(r_slip, shape, cell, 0.5)
    cover = np.zeros(shape)
    if p.cover_rms > 0:
        # Non-negative cover (blades stand up from the ground), mean ~ 2 RMS.
        c = smooth_noise(r_cov, shape, cell, p.cover_wavelength / 2.5)
        cover = np.where(on_stone, 0.0, p.cover_rms * (2.0 + c).clip(0.0))
    return h, alb, sink, slip, cover


def make_heightfield(terrain: Terrain, rng: np.random.Generator, length: float, cell: float = CELL) -> Heightfield:
    """Generate the ground of one run, ``length`` metres along x from the start (plus margins)."""
    x0, y0 = -BEHIND, -HALF_WIDTH
    nx = scipy.fft.next_fast_len(int(np.ceil((length + BEHIND + AHEAD) / cell)) + 1)
    ny = scipy.fft.next_fast_len(int(np.ceil(2 * HALF_WIDTH / cell)) + 1)
    shape = (ny, nx)
    r_geo, r_a, r_b, r_mix = rng.spawn(4)
    if isinstance(terrain, MixedTerrain):
        ha, aa, sa, la, ca = _pure_layers(r_a, shape, cell, x0, y0, terrain.a)
        hb, ab, sb, lb, cb = _pure_layers(r_b, shape, cell, x0, y0, terrain.b)
        m = smooth_noise(r_mix, shape, cell, terrain.patch_wavelength / 2.5)
        if 0 < terrain.fraction < 1:
            thr = np.quantile(m, 1.0 - terrain.fraction)
        else:
            thr = -np.inf if terrain.fraction else np.inf
        w = np.clip((m - thr) / 0.25 + 0.5, 0.0, 1.0)
        h = (1 - w) * ha + w * hb
        alb = (1 - w[..., None]) * aa + w[..., None] * ab
        sink, slip, cover = (1 - w) * sa + w * sb, (1 - w) * la + w * lb, (1 - w) * ca + w * cb
        geo = [terrain.a, terrain.b]
        mixw = w.astype(np.float32)
    else:
        h, alb, sink, slip, cover = _pure_layers(r_a, shape, cell, x0, y0, terrain)
        geo = [terrain]
        mixw = None
    # Mean slope and undulation: the slope range of the (first) terrain, undulation averaged.
    lo, hi = geo[0].slope_deg if len(geo) == 1 else (
        min(g.slope_deg[0] for g in geo), max(g.slope_deg[1] for g in geo))
    slope = float(r_geo.uniform(lo, hi))
    sdir = float(r_geo.uniform(0, 2 * np.pi))
    und = float(np.mean([g.undulation for g in geo]))
    X = x0 + cell * np.arange(nx)[None, :]
    Y = y0 + cell * np.arange(ny)[:, None]
    plane = np.tan(np.radians(slope)) * (np.cos(sdir) * X + np.sin(sdir) * Y)
    hills = und * fractal_surface(r_geo, shape, cell, 1.0, 0.9, 12.0, 4.0)
    support = h + plane + hills
    return Heightfield(
        terrain=terrain, cell=cell, x0=x0, y0=y0,
        height=np.ascontiguousarray(support + cover, dtype=np.float32),
        support=np.ascontiguousarray(support, dtype=np.float32),
        albedo=np.ascontiguousarray(np.clip(alb, 0.0, 1.0), dtype=np.float32),
        sinkage=np.ascontiguousarray(sink, dtype=np.float32),
        slip_offset=np.ascontiguousarray(slip, dtype=np.float32),
        mix=mixw, slope_deg=slope, slope_dir=sdir,
    )


def smoothed(grid: np.ndarray, sigma_m: float, cell: float) -> np.ndarray:
    """Gaussian low-pass of a grid map (``sigma_m`` metres), e.g. the relief a wheel or an eye resolves."""
    s = sigma_m / cell
    return cv2.GaussianBlur(grid.astype(np.float32), (0, 0), sigmaX=s, sigmaY=s, borderType=cv2.BORDER_REPLICATE)
