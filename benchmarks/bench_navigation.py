"""Speed of the E* navigation function and of incremental replanning.

Run: ``python benchmarks/bench_navigation.py [--size 1000] [--repeats 5]``.

Printed, as medians over the repeats: ``planning.navigation_function`` on a uniform and on
a random weighted size × size grid; as a baseline in the same process, 8-connected Dijkstra
of ``scipy.sparse.csgraph`` (compiled, on a prebuilt graph) on the same grids, and the ratio;
and ``IncrementalNavigation.set_cost`` after a 20 × 20 block of cells changes cost, against
recomputing from scratch.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from convexterrain import planning  # noqa: E402
from convexterrain.timing import median_time  # noqa: E402


def graph8(cost: np.ndarray):
    H, W = cost.shape
    idx = np.arange(H * W).reshape(H, W)
    rows, cols, w = [], [], []
    for dr, dc in [(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)]:
        src = idx[max(0, -dr):H - max(0, dr), max(0, -dc):W - max(0, dc)]
        dst = idx[max(0, dr):H - max(0, -dr) or None, max(0, dc):W - max(0, -dc) or None]
        rows.append(src.ravel())
        cols.append(dst.ravel())
        w.append(np.full(src.size, np.hypot(dr, dc)) * cost.ravel()[src.ravel()])
    return coo_matrix((np.concatenate(w), (np.concatenate(cols), np.concatenate(rows))), shape=(H * W,) * 2).tocsr()



def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--size", type=int, default=1000)
    p.add_argument("--repeats", type=int, default=5)
    a = p.parse_args()
    n = a.size
    goal = (n // 2, n // 2)
    rng = np.random.default_rng(0)
    grids = {"uniform": np.ones((n, n)), "weighted": rng.uniform(1.0, 3.0, (n, n))}
    print(f"{n} x {n} grid, goal at the centre, median of {a.repeats}")
    print(f"{'grid':10s} {'E* [s]':>9s} {'Dijkstra-8 [s]':>15s} {'ratio':>7s}")
    for name, cost in grids.items():
        g = graph8(cost)
        t_e = median_time(lambda c=cost: planning.navigation_function(c, goal), a.repeats)
        t_d = median_time(lambda g=g: dijkstra(g, indices=goal[0] * n + goal[1]), a.repeats)
        print(f"{name:10s} {t_e:9.3f} {t_d:15.3f} {t_e / t_d:7.2f}")
    cost = grids["weighted"]
    nav = planning.IncrementalNavigation(cost, goal)
    new = cost.copy()
    new[n // 5:n // 5 + 20, n // 5:n // 5 + 20] *= 2.0
    nav.set_cost(new)  # builds the parent table once
    flip = [cost, new]
    k = [0]

    def replan():
        k[0] ^= 1
        nav.set_cost(flip[k[0]])

    t_inc = median_time(replan, a.repeats)
    t_full = median_time(lambda: planning.navigation_function(new, goal), a.repeats)
    print(f"replanning after a 20 x 20 change: incremental {t_inc:.3f} s ({nav.n_updated_} cells), "
          f"from scratch {t_full:.3f} s, ratio {t_inc / t_full:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
