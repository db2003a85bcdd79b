"""The E* navigation function: convergence to the continuous travel cost, agreement with an
independent Eikonal sweep, obstacles, errors, and incremental replanning."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from convexterrain import DataError, planning

SQ2 = np.sqrt(2.0)


def reference_sweep(cost: np.ndarray, goal: tuple[int, int]) -> np.ndarray:
    """Gauss–Seidel sweeps of the 8-neighbour semi-Lagrangian Eikonal update, scalar loops.

    Independent of the package: it iterates the local update in the four sweep orders until
    nothing changes, instead of marching a wavefront in order of value.
    """
    H, W = cost.shape
    T = np.full((H, W), np.inf)
    T[goal] = 0.0
    pairs = [((-1, 0), (-1, -1)), ((-1, 0), (-1, 1)), ((1, 0), (1, -1)), ((1, 0), (1, 1)),
             ((0, -1), (-1, -1)), ((0, -1), (1, -1)), ((0, 1), (-1, 1)), ((0, 1), (1, 1))]

    def val(r, c):
        return T[r, c] if 0 <= r < H and 0 <= c < W else np.inf

    def update(r, c):
        cc = cost[r, c]
        best = np.inf
        for (ar, ac), (br, bc) in pairs:
            a, b = val(r + ar, c + ac), val(r + br, c + bc)
            if a == np.inf and b == np.inf:
                continue
            if b >= a:
                t = a + cc
            elif a == np.inf or a - b >= cc / SQ2:
                t = b + cc * SQ2
            else:
                t = a + np.sqrt(cc * cc - (a - b) ** 2)
            best = min(best, t)
        return best

    orders = [(range(H), range(W)), (range(H - 1, -1, -1), range(W)), (range(H), range(W - 1, -1, -1)),
              (range(H - 1, -1, -1), range(W - 1, -1, -1))]
    for _ in range(100):
        changed = False
        for rows, cols in orders:
            for r in rows:
                for c in cols:
                    if (r, c) == goal or not np.isfinite(cost[r, c]):
                        continue
                    t = update(r, c)
                    if t < T[r, c] - 1e-13:
                        T[r, c] = t
                        changed = True
        if not changed:
            return T
    raise AssertionError("reference sweep did not converge")


def dijkstra8(cost: np.ndarray, goal: tuple[int, int]) -> np.ndarray:
    """8-connected Dijkstra on the same grid (what E* must not be)."""
    H, W = cost.shape
    idx = np.arange(H * W).reshape(H, W)
    rows, cols, w = [], [], []
    for dr, dc in [(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)]:
        src = idx[max(0, -dr):H - max(0, dr), max(0, -dc):W - max(0, dc)]
        dst = idx[max(0, dr):H - max(0, -dr) or None, max(0, dc):W - max(0, -dc) or None]
        rows.append(src.ravel())
        cols.append(dst.ravel())
        w.append(np.full(src.size, np.hypot(dr, dc)) * cost.ravel()[src.ravel()])
    g = coo_matrix((np.concatenate(w), (np.concatenate(cols), np.concatenate(rows))), shape=(H * W, H * W)).tocsr()
    return dijkstra(g, indices=idx[goal]).reshape(H, W)


@pytest.mark.parametrize("shape, goal", [((81, 81), (40, 40)), ((60, 90), (0, 0)), ((70, 50), (69, 10))])
def test_uniform_grid_converges_to_distance_in_every_direction(shape, goal):
    T = planning.navigation_function(np.ones(shape), goal)
    rr, cc = np.indices(shape)
    D = np.hypot(rr - goal[0], cc - goal[1])
    far = D >= 20
    rel = np.abs(T[far] - D[far]) / D[far]
    assert rel.max() < 0.02
    assert (T[far] >= D[far] - 1e-9).all()  # an upper bound: a path of that cost exists


def test_eight_connected_dijkstra_would_fail_the_same_check():
    # the 2 % criterion is not loose: the graph metric is off by ~8 % at 22.5 degrees
    shape, goal = (81, 81), (40, 40)
    rr, cc = np.indices(shape)
    D = np.hypot(rr - 40, cc - 40)
    far = D >= 20
    Td = dijkstra8(np.ones(shape), goal)
    assert (np.abs(Td[far] - D[far]) / D[far]).max() > 0.05


def test_agrees_with_independent_sweep_on_weighted_grid_with_obstacles():
    rng = np.random.default_rng(3)
    cost = rng.uniform(1.0, 4.0, (23, 29))
    cost[5:18, 12] = np.inf
    cost[3, 3:10] = np.inf
    goal = (20, 25)
    T = planning.navigation_function(cost, goal)
    R = reference_sweep(cost, goal)
    assert np.array_equal(np.isfinite(T), np.isfinite(R))
    fin = np.isfinite(R)
    np.testing.assert_allclose(T[fin], R[fin], rtol=1e-10, atol=1e-10)


def test_two_media_follow_snells_law():
    # Cost 1 for columns < 40, cost 2 beyond; the goal is in the cheap half. The continuous
    # travel cost to a point in the dear half is min over the crossing point q on the interface.
    H, W, k = 81, 80, 40
    cost = np.ones((H, W))
    cost[:, k:] = 2.0
    goal = (40, 15)
    T = planning.navigation_function(cost, goal)
    q = np.linspace(-200, 280, 48001)
    for r, c in [(40, 70), (5, 75), (78, 60), (20, 50)]:
        exact = np.min(np.hypot(q - goal[0], (k - 0.5) - goal[1]) + 2 * np.hypot(r - q, c - (k - 0.5)))
        assert abs(T[r, c] - exact) / exact < 0.03


def test_unreachable_cells_are_inf_and_never_finite():
    cost = np.ones((30, 30))
    cost[:, 15] = np.inf  # a full wall
    T = planning.navigation_function(cost, (5, 5))
    assert np.isinf(T[:, 15:]).all()
    assert np.isfinite(T[:, :15]).all()
    cost = np.ones((20, 20))
    cost[8:13, 8] = cost[8:13, 12] = cost[8, 8:13] = cost[12, 8:13] = np.inf  # goal enclosed
    T = planning.navigation_function(cost, (10, 10))
    assert np.isfinite(T[9:12, 9:12]).all()
    assert np.isinf(T[0]).all()


def test_diagonal_step_between_corner_touching_obstacles():
    # the 8-neighbour stencil lets the wavefront pass diagonally between two obstacles that touch
    # at a corner (the triangle update degenerates to its diagonal edge); planning dilates
    # obstacles by the rover half width before this matters (Sec. 3.5.3)
    cost = np.ones((3, 3))
    cost[0, 1] = cost[1, 0] = np.inf
    cost[1, 2] = cost[2, 1] = np.inf
    cost[1, 1] = 1.0
    T = planning.navigation_function(cost, (1, 1))
    assert T[0, 0] == pytest.approx(SQ2)
    assert T[2, 2] == pytest.approx(SQ2)


@pytest.mark.parametrize("cost, goal, match", [
    (np.ones((4, 4)) * np.nan, (0, 0), "NaN"),
    (np.zeros((4, 4)), (0, 0), "> 0"),
    (-np.ones((4, 4)), (0, 0), "> 0"),
    (np.ones(4), (0, 0), "2-D"),
    (np.ones((4, 4)), (4, 0), "outside"),
    (np.ones((4, 4)), (1.5, 0), "integer"),
    (np.ones((4, 4)), (0,), "pair"),
])
def test_bad_input_is_a_data_error(cost, goal, match):
    with pytest.raises(DataError, match=match):
        planning.navigation_function(cost, goal)


def test_goal_on_obstacle_is_a_data_error():
    cost = np.ones((5, 5))
    cost[2, 2] = np.inf
    with pytest.raises(DataError, match="obstacle"):
        planning.navigation_function(cost, (2, 2))


@settings(deadline=None, max_examples=25)
@given(seed=st.integers(0, 10_000), kind=st.sampled_from(["raise", "lower", "block", "unblock", "mixed"]))
def test_incremental_replanning_equals_from_scratch(seed, kind):
    rng = np.random.default_rng(seed)
    H, W = 40, 50
    cost = rng.uniform(1.0, 3.0, (H, W))
    cost[10:30, 20] = np.inf
    goal = (5, 45)
    nav = planning.IncrementalNavigation(cost, goal)
    for _ in range(3):
        new = nav.cost
        r, c = rng.integers(0, H - 8), rng.integers(0, W - 8)
        block = (slice(r, r + 8), slice(c, c + 8))
        if kind == "raise":
            new[block] *= 3
        elif kind == "lower":
            new[block] = np.where(np.isfinite(new[block]), new[block] / 3, 1.0)
        elif kind == "block":
            new[block] = np.inf
        elif kind == "unblock":
            new[10:30, 20] = 1.0
        else:
            new[block] = rng.uniform(0.5, 6.0, (8, 8))
        new[goal] = 1.0
        got = nav.set_cost(new)
        want = planning.navigation_function(new, goal)
        assert np.array_equal(np.isfinite(got), np.isfinite(want))
        fin = np.isfinite(want)
        np.testing.assert_allclose(got[fin], want[fin], rtol=1e-12, atol=1e-12)


def test_incremental_replanning_touches_only_the_affected_region():
    cost = np.ones((100, 100))
    nav = planning.IncrementalNavigation(cost, (50, 50))
    assert nav.n_updated_ == 100 * 100
    new = nav.cost
    new[90:95, 5:10] = 2.0  # a corner far from the goal: few cells depend on it
    nav.set_cost(new)
    assert 0 < nav.n_updated_ < 0.05 * new.size
    np.testing.assert_allclose(nav.value, planning.navigation_function(new, (50, 50)), rtol=1e-12)
    nav.set_cost(new)
    assert nav.n_updated_ == 0


def test_set_cost_rejects_a_different_shape():
    nav = planning.IncrementalNavigation(np.ones((5, 5)), (0, 0))
    with pytest.raises(DataError, match="shape"):
        nav.set_cost(np.ones((6, 5)))
