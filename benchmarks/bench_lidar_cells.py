"""Time of the PU lidar cell features of one local map of 100 000 points (PU paper Sec. IV-A).

Run: ``python benchmarks/bench_lidar_cells.py [--points 100000] [--repeats 20]``.

The cloud is a 40 m × 40 m patch (6 400 cells of 0.5 m, ~16 points each) of rough ground
with remission. Printed: the median time of :func:`convexterrain.features.lidar_cell_features`
(height range, remission mean and variance, roughness, slope per cell with at least five
points), and, as the baseline run in the same process on the same points, a per-cell loop
that computes the same five features with ``np.cov`` and ``np.linalg.eigh`` cell by cell;
the ratio says what the vectorised gridding buys. The issue asks for well under a second.
"""

from __future__ import annotations

import argparse

import numpy as np

from convexterrain.features.lidar_cells import lidar_cell_features
from convexterrain.timing import median_time


def per_cell_loop(pts: np.ndarray, rem: np.ndarray, cell: float = 0.5) -> np.ndarray:
    key = np.floor(pts[:, :2] / cell).astype(np.int64)
    _, inv = np.unique(key, axis=0, return_inverse=True)
    out = []
    for k in range(inv.max() + 1):
        sel = inv.ravel() == k
        if sel.sum() < 5:
            continue
        p = pts[sel]
        w, v = np.linalg.eigh(np.cov(p.T, bias=True))
        n = v[:, 0] * np.sign(v[2, 0] or 1.0)
        out.append([np.ptp(p[:, 2]), rem[sel].mean(), rem[sel].var(), w[0], np.arccos(min(abs(n[2]), 1.0))])
    return np.array(out)



def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--points", type=int, default=100_000)
    p.add_argument("--repeats", type=int, default=20)
    a = p.parse_args()
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(0, 40, a.points), rng.uniform(0, 40, a.points), rng.normal(0, 0.05, a.points)])
    rem = rng.uniform(0, 1, a.points)
    fast = median_time(lambda: lidar_cell_features(pts, rem), a.repeats)
    slow = median_time(lambda: per_cell_loop(pts, rem), max(1, a.repeats // 10))
    ij, f = lidar_cell_features(pts, rem)
    ref = per_cell_loop(pts, rem)
    agree = np.allclose(np.sort(f[:, 0]), np.sort(ref[:, 0])) and np.allclose(np.sort(f[:, 3]), np.sort(ref[:, 3]))
    print(f"{a.points} points, {len(ij)} cells with >= 5 points")
    print(f"lidar_cell_features  median {fast * 1e3:8.1f} ms")
    print(f"per-cell loop        median {slow * 1e3:8.1f} ms   (baseline, same process)")
    print(f"ratio loop / vectorised: {slow / fast:.0f}x; features agree: {agree}")


if __name__ == "__main__":
    main()
