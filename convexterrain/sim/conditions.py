"""Sensing and terrain conditions of a simulated dataset, for difficulty sweeps.

The default simulator (``SensingConditions()``) is the one every reproduction uses; each
field scales one physical source of difficulty and leaves everything else as it is:

* ``camera_noise``: multiplier of the camera's noise standard deviations, both the colour
  sensor's photon-and-read noise and the structured-light depth sensor's axial noise
  (:mod:`.camera`). 1 is a good RGB-D camera in daylight; 4–8 is a cheap sensor, or the
  same sensor at high gain in poor light.
* ``illumination_spread``: multiplier of the half-width of every terrain's range of light
  intensity between runs, about its centre (:func:`convexterrain.sim.run.simulate_run`).
  Outdoors the default range 0.75–1.15 (±21 %) is broken cloud; 2.5 gives 0.45–1.45
  (±53 %), thin overcast to full sun. The sun's elevation range is unchanged.
* ``mixed_share``: probability that a run on an outdoor terrain is driven over a
  patchwork of that terrain and another outdoor one (:data:`MIXED_PARTNER_FRACTION` of the
  ground, patches of :data:`MIXED_PATCH_WAVELENGTH` m); the run keeps the dominant
  terrain's label, as an operator names the terrain set out on. Indoor concrete is never
  mixed: a corridor floor has no grass or mud patches.
* ``imu_noise``: multiplier of the IMU's white-noise standard deviations (accelerometer and
  gyroscope; the per-run bias and the drivetrain vibration are unchanged). 1 is a MEMS IMU
  rigidly mounted; 4–8 is a consumer part on a soft mount.

Every multiplier of exactly 1 (and a share of 0) leaves the computation untouched, so the
default dataset is bit-identical with or without these parameters (tested).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from ..errors import DataError

#: Fraction of the ground covered by the partner terrain in a mixed run (a minority, so the
#: dominant terrain's label stays right for most frames).
MIXED_PARTNER_FRACTION = 0.3
#: Typical patch size (m) of a mixed run's patchwork: a few frames' worth of ground.
MIXED_PATCH_WAVELENGTH = 2.0


@dataclass(frozen=True)
class SensingConditions:
    """Scalings of the simulator's noise and variation (module docstring); defaults change nothing."""

    camera_noise: float = 1.0
    illumination_spread: float = 1.0
    mixed_share: float = 0.0
    imu_noise: float = 1.0

    def __post_init__(self) -> None:
        for name in ("camera_noise", "illumination_spread", "imu_noise"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and not isinstance(v, bool) and 0 <= v <= 100):
                raise DataError(f"SensingConditions.{name} must be a number in [0, 100], got {v!r}")
        v = self.mixed_share
        if not (isinstance(v, int | float) and not isinstance(v, bool) and 0 <= v <= 1):
            raise DataError(f"SensingConditions.mixed_share must be in [0, 1], got {v!r}")

    @property
    def is_default(self) -> bool:
        return self == SensingConditions()

    def as_dict(self) -> dict:
        return asdict(self)


def spread_range(lo: float, hi: float, factor: float) -> tuple[float, float]:
    """``(lo, hi)`` widened by ``factor`` about its centre; exactly ``(lo, hi)`` when factor == 1.

    Raises ``DataError`` when the widened range would reach zero (no light).
    """
    if factor == 1:
        return lo, hi  # untouched, not recomputed: the default stays bit-identical
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo) * factor
    if centre - half <= 0:
        raise DataError(f"illumination_spread = {factor:g} widens the light range ({lo:g}, {hi:g}) to zero or below")
    return centre - half, centre + half
