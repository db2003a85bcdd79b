"""Trace extraction, the path follower of Eqs. (16)–(20) and the predicted costs of Eqs. (26)–(28)."""

from __future__ import annotations

import numpy as np
import pytest

from convexterrain import DataError, planning
from convexterrain.planning.costs import (
    EPSILON,
    RunningMidrange,
    predicted_cost,
    process_prediction,
    speed_to_cost,
    to_planning_grid,
)
from convexterrain.planning.follower import FollowerGains, PathFollower, virtual_wheel


def test_trace_on_uniform_grid_is_straight_at_any_angle():
    T = planning.navigation_function(np.ones((80, 80)), (70, 75))
    start = np.array([10.0, 40.0])  # ~30 degrees from the axes
    path = np.array(planning.trace(T, start))
    goal = np.array([70.0, 75.0])
    assert np.allclose(path[0], start) and np.allclose(path[-1], goal)
    d = goal - start
    u = d / np.linalg.norm(d)
    off = np.abs(u[0] * (path[:, 1] - start[1]) - u[1] * (path[:, 0] - start[0]))
    assert off.max() < 0.75  # 8-connected paths would zig-zag up to several cells off
    length = np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1))
    assert length < 1.02 * np.linalg.norm(d)


def test_trace_goes_around_obstacles_and_descends():
    cost = np.ones((40, 40))
    cost[5:35, 20] = np.inf
    T = planning.navigation_function(cost, (20, 35))
    path = np.array(planning.trace(T, (20, 5)))
    cells = np.clip(np.round(path).astype(int), 0, 39)
    assert np.isfinite(T[cells[:, 0], cells[:, 1]]).all()
    assert path[:, 0].min() < 5 or path[:, 0].max() > 34  # it went round an end of the wall
    assert np.allclose(path[-1], (20, 35))


def test_trace_errors():
    cost = np.ones((10, 10))
    cost[:, 5] = np.inf
    T = planning.navigation_function(cost, (0, 0))
    with pytest.raises(DataError, match="cannot reach"):
        planning.trace(T, (0, 9))
    with pytest.raises(DataError, match="outside"):
        planning.trace(T, (20, 0))
    with pytest.raises(DataError, match="2-D"):
        planning.trace(np.ones(5), (0, 0))


def test_follower_uses_table2_gains_and_eqs_16_to_18():
    g = FollowerGains()
    assert (g.k_alpha, g.k_rho, g.delta1, g.delta2, g.v_max) == (0.2, 0.097, 0.285, 0.507, 0.06)
    f = PathFollower([[1.0, 0.0], [2.0, 0.0], [3.0, 1.0]])
    v, w = f.command(0.0, 0.0, np.pi / 2)  # far from the goal, facing +y, waypoint along +x
    assert v == g.v_max and w == pytest.approx(g.k_alpha * (-np.pi / 2))
    assert f.i == 0
    f.command(0.6, 0.0, 0.0)  # 0.4 m from waypoint 0 < δ2: switch to the next one (Eq. 18)
    assert f.i == 1
    v, _ = f.command(2.9, 0.9, 0.0)  # ρ < δ1: proportional speed (Eq. 16)
    assert v == pytest.approx(g.k_rho * np.hypot(0.1, 0.1))


def test_follower_drives_a_unicycle_to_the_goal():
    f = PathFollower([[1.0, 0.5], [3.0, 0.5]])
    x, y, th, dt = 0.0, 0.0, 0.0, 0.1
    for _ in range(3000):
        v, w = f.command(x, y, th)
        x, y, th = x + v * np.cos(th) * dt, y + v * np.sin(th) * dt, th + w * dt
    assert np.hypot(x - 3.0, y - 0.5) < 0.02


def test_virtual_wheel_eqs_19_20():
    eta, omega = virtual_wheel(0.06, 0.1)
    assert eta == pytest.approx(np.arctan(0.1 * 0.324 / 0.06))
    assert omega == pytest.approx(0.06 / np.cos(eta))
    assert virtual_wheel(0.06, 0.0) == (0.0, pytest.approx(0.06))


def test_predicted_cost_eq_27_and_midrange_eq_28():
    mid = RunningMidrange()
    assert np.isnan(mid.value)
    mid.update([0.2, 0.5, np.nan])
    mid.update([0.3])
    assert mid.value == pytest.approx(0.35)
    rp = predicted_cost([0.1, 0.35, 0.6, np.nan], mid.value)
    np.testing.assert_array_equal(rp, [EPSILON, 0.0, -EPSILON, 0.0])  # soft (low) is good: + speed
    np.testing.assert_array_equal(predicted_cost([0.1, 0.6], 0.35, good="high"), [-EPSILON, EPSILON])
    np.testing.assert_array_equal(predicted_cost([0.1], np.nan), [0.0])
    with pytest.raises(DataError):
        predicted_cost([0.1], 0.3, good="soft")


def test_dilation_spreads_the_worst_prediction_over_the_half_width_then_smooths():
    rp = np.full((41, 41), EPSILON)
    rp[20, 20] = -EPSILON
    known = np.ones_like(rp, dtype=bool)
    out = process_prediction(rp, known, dilation_radius=4.6, lambda_le=1)  # no smoothing with 1 tap
    rr, cc = np.indices(rp.shape)
    disc = np.hypot(rr - 20, cc - 20) <= 4.6
    np.testing.assert_allclose(out[disc], -EPSILON)
    np.testing.assert_allclose(out[~disc], EPSILON)
    smooth = process_prediction(rp, known, dilation_radius=4.6)
    assert smooth.min() >= -EPSILON - 1e-12 and smooth.max() <= EPSILON + 1e-12
    assert -EPSILON < smooth[20, 25] < EPSILON  # the edge is blurred over one G_l cell
    # cells without a prediction do not spread, but receive the worst neighbour
    known2 = np.zeros_like(known)
    known2[20, 20] = True
    out2 = process_prediction(rp, known2, dilation_radius=2, lambda_le=1)
    assert out2[20, 22] == -EPSILON and out2[20, 23] == 0.0


def test_grids_and_speed_to_cost():
    g = to_planning_grid(np.array([[1.0, 2.0]]), 5)
    assert g.shape == (5, 10) and g[4, 9] == 2.0
    np.testing.assert_allclose(speed_to_cost([0.5, 2.0, -1.0]), [2.0, 1.0, 1 / EPSILON])
