"""Physical parameters of the five terrain types of the TRAL paper (Sec. V-A) and their mixtures.

Every number here describes the *ground*, never a method's expected output: geometry
(roughness spectrum and amplitude, slopes, discrete stones), mechanics (sinkage, rolling
resistance, slip, friction), appearance (albedo, texture statistics, wetness) and the
lighting conditions under which the paper's runs were recorded (the concrete runs were
indoors, in a corridor). The values were fixed from the paper's descriptions of the
terrains and typical field-robotics magnitudes before anything downstream was run.

``MixedTerrain`` combines two parameter sets in spatial patches; it stands in for the
unfamiliar terrains of Sec. V-D when a terrain outside the five is wanted.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

from ..errors import DataError


@dataclass(frozen=True)
class TerrainParams:
    """One terrain type, described physically.

    Parameters
    ----------
    name : str
        Terrain name.
    rms_height : float
        RMS height (m) of the continuous, fractal part of the surface.
    hurst : float
        Hurst exponent H of the fractal part: the isotropic 2-D height spectrum falls as
        ``k^-(2 + 2H)`` between ``1 / corner_wavelength`` and ``1 / min_wavelength``.
    corner_wavelength, min_wavelength : float
        Longest and shortest wavelength (m) of the fractal band (flat spectrum below the
        corner, nothing above the cut-off).
    cover_rms : float
        RMS height (m) of a compliant cover on the ground (grass blades, leaf litter): the
        camera sees it, the wheels press it flat and roll on the ground beneath.
    cover_wavelength : float
        Typical size (m) of the cover's elements.
    slope_deg : (float, float)
        Range of the mean slope magnitude of a run (degrees), drawn uniformly per run.
    undulation : float
        Amplitude (m) of long-wavelength (4–12 m) hills on top of the mean slope.
    stone_density : float
        Discrete stones (pebbles / rocks) per square metre.
    stone_radius : (float, float)
        Range of stone radii (m), log-uniform.
    stone_height_ratio : float
        Stone height over radius (stones are partly buried ellipsoids).
    sinkage : float
        Static wheel sinkage (m) under the robot's nominal wheel load.
    softness_variation : float
        Relative spatial standard deviation of the sinkage (soft and firm patches).
    rolling_resistance : float
        Rolling-resistance coefficient on this ground (force / normal load).
    slip_base, slip_speed, slip_slope : float
        Longitudinal slip ratio model ``s = base + speed * v + slope * uphill_angle`` (v in m/s,
        angle in rad), before the spatial slip fluctuation.
    slip_noise : float
        Standard deviation of the spatial slip fluctuation (ground patches that grip
        better or worse), correlation length ~0.5 m.
    friction : float
        Tyre–ground friction coefficient; it bounds accelerations and sets the skid-steer
        turning resistance.
    albedo : (float, float, float)
        Mean linear RGB reflectance of the ground.
    albedo_contrast : float
        Standard deviation of the log-reflectance texture.
    texture_wavelength : float
        Dominant wavelength (m) of the reflectance texture (blades of grass, mud clods...).
    stone_albedo : (float, float, float)
        Mean reflectance of the stones.
    debris_fraction : float
        Fraction of the surface covered by light debris patches (leaves, wood chips in mud).
    wetness : float
        0 (dry) .. 1 (soaked); darkens the reflectance (water fills the pores).
    indoor : bool
        Indoor lighting (ceiling lights, near-vertical, diffuse) instead of the sun.
    sun_elevation_deg : (float, float)
        Range of the light elevation of a run (degrees above the horizon).
    light_intensity : (float, float)
        Range of the irradiance scale of a run (1 = nominal exposure).
    ambient : float
        Fraction of the irradiance that is diffuse (sky, walls): shading is
        ``ambient + (1 - ambient) * max(0, n . l)``.
    """

    name: str
    rms_height: float
    hurst: float
    corner_wavelength: float
    min_wavelength: float
    cover_rms: float
    cover_wavelength: float
    slope_deg: tuple[float, float]
    undulation: float
    stone_density: float
    stone_radius: tuple[float, float]
    stone_height_ratio: float
    sinkage: float
    softness_variation: float
    rolling_resistance: float
    slip_base: float
    slip_speed: float
    slip_slope: float
    slip_noise: float
    friction: float
    albedo: tuple[float, float, float]
    albedo_contrast: float
    texture_wavelength: float
    stone_albedo: tuple[float, float, float]
    debris_fraction: float
    wetness: float
    indoor: bool
    sun_elevation_deg: tuple[float, float]
    light_intensity: tuple[float, float]
    ambient: float

    def __post_init__(self) -> None:
        for f in ("rms_height", "cover_rms", "cover_wavelength", "corner_wavelength", "min_wavelength", "undulation",
                  "stone_density", "sinkage",
                  "softness_variation", "rolling_resistance", "slip_base", "slip_speed", "slip_slope", "slip_noise",
                  "albedo_contrast", "texture_wavelength", "debris_fraction", "wetness", "ambient"):
            v = getattr(self, f)
            if not (isinstance(v, int | float) and v >= 0):
                raise DataError(f"TerrainParams.{f} must be a non-negative number, got {v!r}")
        if not 0 < self.hurst < 1:
            raise DataError(f"TerrainParams.hurst must be in (0, 1), got {self.hurst}")
        if not self.min_wavelength < self.corner_wavelength:
            raise DataError("TerrainParams.min_wavelength must be below corner_wavelength")
        if not 0 < self.friction <= 2:
            raise DataError(f"TerrainParams.friction must be in (0, 2], got {self.friction}")
        if not (0 < self.stone_radius[0] <= self.stone_radius[1]):
            raise DataError(f"TerrainParams.stone_radius must be 0 < min <= max, got {self.stone_radius}")

    def as_dict(self) -> dict:
        """JSON-ready parameters (tuples become lists)."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}


@dataclass(frozen=True)
class MixedTerrain:
    """Two terrain types in random spatial patches (an unfamiliar terrain).

    Parameters
    ----------
    a, b : TerrainParams
        The two parameter sets.
    fraction : float
        Fraction of the surface covered by ``b``.
    patch_wavelength : float
        Typical patch size (m) of the patch pattern.
    name : str
        Defaults to ``"a+b"``.
    """

    a: TerrainParams
    b: TerrainParams
    fraction: float = 0.5
    patch_wavelength: float = 2.0
    name: str = field(default="")

    def __post_init__(self) -> None:
        if not 0 <= self.fraction <= 1:
            raise DataError(f"MixedTerrain.fraction must be in [0, 1], got {self.fraction}")
        if not self.patch_wavelength > 0:
            raise DataError(f"MixedTerrain.patch_wavelength must be positive, got {self.patch_wavelength}")
        if not self.name:
            object.__setattr__(self, "name", f"{self.a.name}+{self.b.name}")

    def as_dict(self) -> dict:
        return {"name": self.name, "a": self.a.as_dict(), "b": self.b.as_dict(), "fraction": self.fraction,
                "patch_wavelength": self.patch_wavelength}


_COMMON_OUTDOOR = dict(indoor=False, sun_elevation_deg=(25.0, 70.0), light_intensity=(0.75, 1.15), ambient=0.35)

TERRAINS: dict[str, TerrainParams] = {
    # Indoor corridor floor: smooth and hard (Sec. V-A), ceiling lights.
    "concrete": TerrainParams(
        name="concrete", rms_height=0.0008, hurst=0.8, corner_wavelength=2.0, min_wavelength=0.01,
        cover_rms=0.0, cover_wavelength=0.02,
        slope_deg=(0.0, 0.5), undulation=0.002, stone_density=0.0, stone_radius=(0.01, 0.01),
        stone_height_ratio=0.0, sinkage=0.0, softness_variation=0.0, rolling_resistance=0.015,
        slip_base=0.01, slip_speed=0.005, slip_slope=0.2, slip_noise=0.005, friction=0.8,
        albedo=(0.50, 0.50, 0.48), albedo_contrast=0.06, texture_wavelength=0.05, stone_albedo=(0.5, 0.5, 0.5),
        debris_fraction=0.0, wetness=0.0, indoor=True, sun_elevation_deg=(75.0, 90.0),
        light_intensity=(0.8, 1.0), ambient=0.6,
    ),
    # Low ruggedness, small slips where the slope is larger (Sec. V-A).
    "grass": TerrainParams(
        name="grass", rms_height=0.006, hurst=0.6, corner_wavelength=1.0, min_wavelength=0.04,
        cover_rms=0.008, cover_wavelength=0.02,
        slope_deg=(1.0, 8.0), undulation=0.05, stone_density=0.0, stone_radius=(0.01, 0.01),
        stone_height_ratio=0.0, sinkage=0.010, softness_variation=0.3, rolling_resistance=0.07,
        slip_base=0.04, slip_speed=0.02, slip_slope=0.8, slip_noise=0.02, friction=0.6,
        albedo=(0.20, 0.38, 0.12), albedo_contrast=0.35, texture_wavelength=0.02, stone_albedo=(0.3, 0.3, 0.25),
        debris_fraction=0.05, wetness=0.2, **_COMMON_OUTDOOR,
    ),
    # Wet and soft, a lot of slip; weathered leaves and wood chips (Sec. V-A).
    "mud": TerrainParams(
        name="mud", rms_height=0.015, hurst=0.7, corner_wavelength=0.8, min_wavelength=0.05,
        cover_rms=0.003, cover_wavelength=0.06,
        slope_deg=(0.0, 4.0), undulation=0.03, stone_density=0.0, stone_radius=(0.01, 0.01),
        stone_height_ratio=0.0, sinkage=0.035, softness_variation=0.4, rolling_resistance=0.14,
        slip_base=0.12, slip_speed=0.10, slip_slope=1.0, slip_noise=0.05, friction=0.35,
        albedo=(0.30, 0.22, 0.15), albedo_contrast=0.25, texture_wavelength=0.15, stone_albedo=(0.4, 0.3, 0.2),
        debris_fraction=0.15, wetness=0.8, **_COMMON_OUTDOOR,
    ),
    # Rough, small rocks; high power consumption (Sec. V-A).
    "pebble": TerrainParams(
        name="pebble", rms_height=0.004, hurst=0.7, corner_wavelength=1.0, min_wavelength=0.02,
        cover_rms=0.0, cover_wavelength=0.02,
        slope_deg=(0.0, 3.0), undulation=0.02, stone_density=300.0, stone_radius=(0.012, 0.035),
        stone_height_ratio=0.6, sinkage=0.008, softness_variation=0.3, rolling_resistance=0.09,
        slip_base=0.05, slip_speed=0.03, slip_slope=0.8, slip_noise=0.03, friction=0.55,
        albedo=(0.45, 0.42, 0.38), albedo_contrast=0.15, texture_wavelength=0.03, stone_albedo=(0.55, 0.52, 0.47),
        debris_fraction=0.0, wetness=0.0, **_COMMON_OUTDOOR,
    ),
    # Larger rocks, the most challenging; experts make detours (Sec. V-A).
    "rock": TerrainParams(
        name="rock", rms_height=0.015, hurst=0.7, corner_wavelength=1.5, min_wavelength=0.02,
        cover_rms=0.0, cover_wavelength=0.02,
        slope_deg=(0.0, 6.0), undulation=0.06, stone_density=0.9, stone_radius=(0.06, 0.25),
        stone_height_ratio=0.55, sinkage=0.003, softness_variation=0.2, rolling_resistance=0.05,
        slip_base=0.05, slip_speed=0.03, slip_slope=0.6, slip_noise=0.04, friction=0.7,
        albedo=(0.36, 0.33, 0.29), albedo_contrast=0.2, texture_wavelength=0.08, stone_albedo=(0.55, 0.53, 0.50),
        debris_fraction=0.0, wetness=0.0, **_COMMON_OUTDOOR,
    ),
}

Terrain = TerrainParams | MixedTerrain


def resolve_terrain(terrain: object) -> Terrain:
    """Return the parameters for a terrain name, ``TerrainParams`` or ``MixedTerrain``.

    A name ``"a+b"`` made of two known names gives the 50 / 50 mixture of the two.

    Raises
    ------
    DataError
        For an unknown name or any other type.
    """
    if isinstance(terrain, TerrainParams | MixedTerrain):
        return terrain
    if isinstance(terrain, str):
        if terrain in TERRAINS:
            return TERRAINS[terrain]
        parts = terrain.split("+")
        if len(parts) == 2 and all(p in TERRAINS for p in parts):
            return MixedTerrain(TERRAINS[parts[0]], TERRAINS[parts[1]])
        raise DataError(f"unknown terrain {terrain!r}; known: {', '.join(TERRAINS)} (or 'a+b' for a mixture)")
    raise DataError(f"terrain must be a name, TerrainParams or MixedTerrain, got {type(terrain).__name__}")


def mix(a: object, b: object, fraction: float = 0.5, patch_wavelength: float = 2.0) -> MixedTerrain:
    """Mixture of two terrains in spatial patches (``b`` covers ``fraction`` of the ground)."""
    ta, tb = resolve_terrain(a), resolve_terrain(b)
    if not isinstance(ta, TerrainParams) or not isinstance(tb, TerrainParams):
        raise DataError("mix() combines two pure terrain types")
    return MixedTerrain(ta, tb, fraction=float(fraction), patch_wavelength=float(patch_wavelength))
