"""The two test sites of the PU traversability paper (Sec. V), built procedurally.

* :func:`campus_scene`: a street with curbs (14 cm) and two curb cuts, paved walkways,
  lawns of short and medium grass, a flowering meadow of tall grass, a dirt path, a hedge,
  trees with shrubs, bollards, benches, a parked car, a building with a raised plaza
  reached by five 16 cm steps (Figs. 3 and 5).
* :func:`forest_scene`: a curving dirt road with ruts and gravel, grass verges of varying
  height, forest floor with trunks, woody undergrowth and fallen logs, and grassy clearings
  (Figs. 2 and 4).

Each scene carries the way-points of the paper's tracks in ``Scene.routes``: Robot1's
training and evaluation drives on the campus, its forest track, Robot2's short training and
evaluation drives on the campus. The layout is fixed; the seed draws the textures, grass
heights, trees and clutter. Heights and densities are ordinary magnitudes for such sites,
set before any classifier was run.
"""

from __future__ import annotations

import numpy as np

from .lidar_scene import Canvas, Scene

STREET = (25.8, 33.2)  # y range of the asphalt between the two curbs
CURB_H = 0.14
CURB_CUTS = ((19.5, 22.0), (69.5, 72.0))  # x ranges where the walkways ramp down to the street


def _trees(c: Canvas, region: np.ndarray, density: float, r_range: tuple[float, float], min_gap: float,
           shrub_fraction: float = 0.0) -> list[tuple[float, float, float]]:
    """Trunks placed by dart throwing (Poisson disc) inside ``region``; some with a shrub ring."""
    rng = c.rng
    area = float(region.sum()) * c.res**2
    n_try = rng.poisson(density * area * 3)
    idx = np.flatnonzero(region.ravel())
    placed: list[tuple[float, float, float]] = []
    for k in rng.choice(idx, size=min(n_try, idx.size), replace=False) if idx.size else []:
        if len(placed) >= density * area:
            break
        x, y = c.X.ravel()[k], c.Y.ravel()[k]
        if all((x - a) ** 2 + (y - b) ** 2 >= min_gap**2 for a, b, _ in placed):
            placed.append((x, y, rng.uniform(*r_range)))
    for x, y, r in placed:
        if rng.random() < shrub_fraction:
            ring = c.disc(x, y, rng.uniform(1.0, 1.8)) & region
            c.vegetation(ring, rng.uniform(0.6, 1.2), 8.0, woody=True, material="undergrowth")
        c.column(c.disc(x, y, r), 3.0, "bark")
    return placed


def campus_scene(seed: int | np.random.SeedSequence = 0, res: float = 0.1) -> Scene:
    """The campus (100 m × 60 m): Robot1's training and campus tracks, Robot2's tracks."""
    c = Canvas("campus", (100.0, 60.0), res, np.random.default_rng(seed))
    X, Y = c.X, c.Y
    s0, s1 = STREET
    lawn_s, lawn_n = Y < s0 - 3.2, Y >= s1 + 3.2
    walk_s, walk_n = (Y >= s0 - 3.2) & (Y < s0 - 0.2), (Y >= s1 + 0.2) & (Y < s1 + 3.2)
    curb = ((Y >= s0 - 0.2) & (Y < s0)) | ((Y >= s1) & (Y < s1 + 0.2))
    street = (Y >= s0) & (Y < s1)

    # Heights: lawns undulate gently; paving is flat to a few mm; the street has a camber.
    c.ground[:] = CURB_H + c.smooth_noise(0.05, 0.003)
    lawn = lawn_s | lawn_n
    c.ground[lawn] += (c.smooth_noise(4.0, 0.06) + c.smooth_noise(0.4, 0.012))[lawn]
    mid, half = (s0 + s1) / 2, (s1 - s0) / 2
    c.ground[street] = (0.04 * (1 - ((Y - mid) / half) ** 2) + c.smooth_noise(0.05, 0.002))[street]
    for x0, x1 in CURB_CUTS:  # the walkway ramps down to street level over 1.5 m
        for edge, sign in ((s0, -1.0), (s1, 1.0)):
            d = sign * (Y - edge)  # distance from the street edge into the walkway
            ramp = (X >= x0) & (X < x1) & (d >= 0) & (d < 1.7)
            c.ground[ramp] = (CURB_H * np.clip((d - 0.2) / 1.5, 0, 1))[ramp]
    c.surface(lawn, "soil", firm=False)
    c.surface(walk_s | walk_n, "paving", firm=True, rel_sd=0.05)
    c.surface(curb, "curbstone", firm=True)
    c.surface(street, "asphalt", firm=True, rel_sd=0.1)

    # Lawns: short everywhere, a medium patch, a flowering meadow of tall grass.
    c.vegetation(lawn, 0.05 + c.smooth_noise(1.5, 0.012), 40.0, woody=False)
    medium = lawn_n & c.box(40, 56, 38, 50)
    c.vegetation(medium, 0.2 + c.smooth_noise(1.0, 0.03), 25.0, woody=False, flowers=0.03)
    meadow = lawn_n & c.box(8, 35, 42, 57)
    c.vegetation(meadow, 0.4 + c.smooth_noise(1.0, 0.06), 15.0, woody=False, flowers=0.15)
    south_meadow = lawn_s & c.box(30, 50, 2, 12)
    c.vegetation(south_meadow, 0.35 + c.smooth_noise(1.0, 0.06), 15.0, woody=False, flowers=0.1)

    # A dirt path north through the lawn, a paved footpath south, flush with the lawn.
    dirt = lawn_n & (np.abs(X - 38.0) < 0.9) & (Y < 58)
    c.veg[dirt] = 0.0
    c.surface(dirt, "dirt", firm=False, rel_sd=0.12)
    c.ground[dirt] += c.smooth_noise(0.2, 0.015)[dirt]
    foot = lawn_s & (np.abs(X - 85.0) < 1.0) & (Y > 4)
    c.veg[foot] = 0.0
    c.surface(foot, "concrete", firm=True, rel_sd=0.05)

    # Building with a raised plaza and five 16 cm steps.
    plaza = c.box(62, 96, 44, 52)
    c.veg[plaza] = 0.0
    c.ground[plaza] = CURB_H + 0.8
    c.surface(plaza, "concrete", firm=True, rel_sd=0.05)
    for k in range(5):
        step = c.box(70, 80, 41.6 + 0.48 * k, 41.6 + 0.48 * (k + 1))
        c.veg[step] = 0.0
        c.ground[step] = CURB_H + 0.16 * (k + 1)
        c.surface(step, "concrete", firm=True, rel_sd=0.05)
    c.column(c.box(62, 100, 52, 60), 3.0, "wall")

    # Clutter: hedge, trees with shrubs, bollards, benches, a parked car.
    c.vegetation(c.box(50, 80, 20.0, 21.2), 1.0, 12.0, woody=True, material="undergrowth")
    keep_clear = (meadow | medium | dirt | foot | plaza | c.box(60, 100, 40, 60)
                  | c.box(0, 100, s0 - 4.5, s1 + 4.5))
    _trees(c, lawn & ~keep_clear, 0.004, (0.15, 0.3), 8.0, shrub_fraction=0.4)
    for x in np.arange(60.0, 92.0, 6.0):
        c.column(c.disc(x, s1 + 0.8, 0.1), 0.9, "metal")
    for x in (45.0, 80.0):
        c.column(c.box(x, x + 1.8, s1 + 2.5, s1 + 3.0), 0.45, "wood")
    c.column(c.box(52, 56.5, s0 + 0.4, s0 + 2.2), 1.45, "metal")

    c.routes = {
        # Robot1 training: street, up a curb cut, walkway, lawn, meadow, dirt path, medium grass, street.
        "robot1_train": [(3, 30), (18, 30.5), (20.7, 35), (28, 38.5), (25, 47), (14, 53), (30, 52), (38, 56),
                         (38, 40), (47, 44), (52, 38), (70.7, 35), (72, 30), (97, 30)],
        # Robot1 campus evaluation: south walkway, lawn, meadow, footpath.
        "robot1_campus": [(5, 24), (12, 16), (25, 8), (40, 7), (55, 12), (70, 14), (85, 9), (85, 22), (97, 24)],
        # Robot2 short training: street and a walkway through the curb cut.
        "robot2_train": [(5, 29), (40, 29), (70.7, 27), (78, 24), (96, 24)],
        # Robot2 evaluation: north walkway, street, walkway again.
        "robot2_campus": [(5, 35), (19, 35), (20.7, 31), (40, 31.5), (68, 31), (70.7, 35), (95, 35)],
    }
    return c.scene()


def forest_scene(seed: int | np.random.SeedSequence = 0, res: float = 0.1) -> Scene:
    """The forest track (140 m × 50 m): Robot1's dirt-road evaluation (Fig. 2)."""
    c = Canvas("forest", (140.0, 50.0), res, np.random.default_rng(seed))
    X, Y = c.X, c.Y
    centre = 25.0 + 4.0 * np.sin(2 * np.pi * X / 90.0)
    d = np.abs(Y - centre)
    road, verge, forest = d < 2.0, (d >= 2.0) & (d < 4.5), d >= 4.5

    base = 0.02 * X + c.smooth_noise(12.0, 0.5)
    c.ground[:] = base + c.smooth_noise(0.3, 0.04) + c.smooth_noise(1.5, 0.05)
    ruts = -0.04 * (np.exp(-(((Y - centre) - 0.8) / 0.2) ** 2) + np.exp(-(((Y - centre) + 0.8) / 0.2) ** 2))
    c.ground[road] = (base + ruts + c.smooth_noise(0.1, 0.008))[road]
    c.ground[verge] = (base + c.smooth_noise(0.5, 0.02))[verge]
    c.surface(road, "dirt", firm=False, rel_sd=0.1)
    gravel = road & (c.smooth_noise(1.5, 1.0) > 0.5)
    c.surface(gravel, "gravel", firm=False, rel_sd=0.15)
    c.surface(verge, "soil", firm=False)
    c.surface(forest, "forest_floor", firm=False, rel_sd=0.2)

    c.vegetation(verge, np.clip(0.25 + c.smooth_noise(2.0, 0.12), 0.05, 0.55), 20.0, woody=False, flowers=0.05)
    clearings = np.zeros_like(road)
    for cx in (35.0, 62.0, 110.0):
        side = 1.0 if cx != 62.0 else -1.0
        cy = 25.0 + 4.0 * np.sin(2 * np.pi * cx / 90.0) + side * 11.0
        clearings |= c.disc(cx, cy, 7.0)
    clearings &= forest
    c.vegetation(clearings, np.clip(0.2 + c.smooth_noise(1.5, 0.08), 0.05, 0.45), 20.0, woody=False, flowers=0.1)
    wood = forest & ~clearings
    under = wood & (c.smooth_noise(2.5, 1.0) > 0.35)
    c.vegetation(under, np.clip(0.8 + c.smooth_noise(1.0, 0.3), 0.3, 1.5), 6.0, woody=True, material="undergrowth")
    _trees(c, wood & (d >= 5.0), 0.06, (0.08, 0.3), 2.0)
    rng = c.rng
    for _ in range(10):  # fallen logs: 0.3 m thick, 3–6 m long
        x0, y0 = rng.uniform(0, 140), rng.uniform(0, 50)
        if abs(y0 - (25.0 + 4.0 * np.sin(2 * np.pi * x0 / 90.0))) < 6.0:
            continue
        a, length = rng.uniform(0, np.pi), rng.uniform(3, 6)
        u, v = (X - x0) * np.cos(a) + (Y - y0) * np.sin(a), -(X - x0) * np.sin(a) + (Y - y0) * np.cos(a)
        c.column(wood & (np.abs(u) < length / 2) & (np.abs(v) < 0.15), 0.3, "wood")

    xs = np.arange(3.0, 138.0, 10.0)
    track = [(float(x), float(25.0 + 4.0 * np.sin(2 * np.pi * x / 90.0))) for x in xs]
    # A detour over the grass of the clearing south of the road at x = 62 (Fig. 4's grass).
    k = int(np.searchsorted(xs, 62.0))
    cy = 25.0 + 4.0 * np.sin(2 * np.pi * 62.0 / 90.0) - 11.0
    track[k:k] = [(58.0, cy + 2.0), (63.0, cy - 2.0), (66.0, cy + 3.0)]
    c.routes = {"robot1_forest": track}
    return c.scene()
