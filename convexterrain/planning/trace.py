"""Trace extraction: gradient descent on the navigation function (RTILE paper Sec. 2.8)."""

from __future__ import annotations

import numpy as np

from .._validation import as_real_array
from ..errors import DataError


def _descent_field(T: np.ndarray) -> np.ndarray:
    """Upwind (Godunov) descent direction of T per cell, shape (H, W, 2) in (row, col).

    Along each axis the difference is taken towards the smaller neighbour, so that the
    field is finite wherever T is, even next to obstacles (whose value is inf).
    """
    P = np.pad(T, 1, constant_values=np.inf)
    out = np.zeros(T.shape + (2,))
    for axis, (lo, hi) in enumerate([(P[:-2, 1:-1], P[2:, 1:-1]), (P[1:-1, :-2], P[1:-1, 2:])]):
        nb = np.minimum(lo, hi)
        with np.errstate(invalid="ignore"):
            slope = np.where(nb < T, T - nb, 0.0)
        out[..., axis] = np.where(lo < hi, -slope, slope)  # move towards the smaller neighbour
    out[~np.isfinite(T)] = 0.0
    return out


def _bilinear(field: np.ndarray, ok: np.ndarray, p: np.ndarray) -> np.ndarray | float:
    """Bilinear interpolation of ``field`` at continuous (row, col) ``p`` over the ``ok`` corners."""
    h, w = ok.shape
    r0, c0 = int(np.floor(p[0])), int(np.floor(p[1]))
    acc, wsum = 0.0, 0.0
    for dr in (0, 1):
        for dc in (0, 1):
            r, c = r0 + dr, c0 + dc
            if 0 <= r < h and 0 <= c < w and ok[r, c]:
                wt = (1 - abs(p[0] - r)) * (1 - abs(p[1] - c))
                acc = acc + wt * field[r, c]
                wsum += wt
    return acc / wsum if wsum > 0 else np.inf


def trace(T, start, *, step: float = 0.5, goal_radius: float = 1.0, max_steps: int | None = None,
          ) -> list[tuple[float, float]]:
    """Path from ``start`` to the goal by gradient descent on the navigation function ``T``.

    Parameters
    ----------
    T : array_like (H, W)
        Navigation function (:func:`navigation_function`); its zero is the goal.
    start : (float, float)
        Start position (row, col), in cell units; a cell centre is an integer position.
    step : float
        Step length in cells.
    goal_radius : float
        The descent stops within this distance of the goal, which is appended.
    max_steps : int, optional
        Safety bound; default 20 (H + W) / step.

    Returns
    -------
    list of (row, col) floats from ``start`` to the goal.

    Notes
    -----
    Each step follows the bilinearly interpolated upwind gradient. A step that would not
    decrease the interpolated T (at a ridge, or against an obstacle corner) is replaced by a
    move to the centre of the lowest of the 8 neighbours of the current cell, which always
    decreases T since the navigation function has no local minimum besides the goal.
    """
    T = as_real_array(T, "T", ndim=2, allow_inf=True)  # inf: unreachable cells
    if T.size == 0 or (T < 0).any():
        raise DataError(f"T must be a non-empty navigation function (values >= 0), got shape {T.shape}")
    step, goal_radius = float(as_real_array(step, "step", ndim=0)), float(as_real_array(goal_radius, "goal_radius",
                                                                                           ndim=0))
    if step <= 0 or goal_radius < 0:
        raise DataError(f"step must be > 0 and goal_radius >= 0, got {step!r}, {goal_radius!r}")
    if max_steps is not None and not (isinstance(max_steps, int | np.integer) and max_steps >= 1):
        raise DataError(f"max_steps must be a positive integer or None, got {max_steps!r}")
    p = as_real_array(start, "start", allow_nan=True, allow_inf=True)
    if p.shape != (2,) or not np.isfinite(p).all():
        raise DataError(f"start must be a finite (row, col) pair, got {start!r}")
    h, w = T.shape
    if not (-0.5 <= p[0] <= h - 0.5 and -0.5 <= p[1] <= w - 0.5):
        raise DataError(f"start {tuple(start)} lies outside the grid of shape {T.shape}")
    cell = (int(np.clip(round(p[0]), 0, h - 1)), int(np.clip(round(p[1]), 0, w - 1)))
    if not np.isfinite(T[cell]):
        raise DataError(f"start {tuple(start)} cannot reach the goal (T is inf there)")
    goal = np.array(np.unravel_index(np.argmin(T), T.shape), dtype=float)
    if T[tuple(goal.astype(int))] != 0:
        raise DataError("T has no zero: not a navigation function")
    ok = np.isfinite(T)
    field = _descent_field(T)
    max_steps = max_steps or int(20 * (h + w) / step)
    path = [(float(p[0]), float(p[1]))]
    value = _bilinear(T, ok, p)
    for _ in range(max_steps):
        if np.hypot(*(p - goal)) <= goal_radius:
            break
        g = _bilinear(field, ok, p)
        norm = float(np.hypot(*g)) if np.all(np.isfinite(g)) else 0.0
        q = p + step * g / norm if norm > 0 else p
        v = _bilinear(T, ok, q) if norm > 0 else np.inf
        if not v < value:
            r, c = (int(np.clip(round(p[0]), 0, h - 1)), int(np.clip(round(p[1]), 0, w - 1)))
            best, q = T[r, c], None
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    rr, cc = r + dr, c + dc
                    if 0 <= rr < h and 0 <= cc < w and T[rr, cc] < best:
                        best, q = T[rr, cc], np.array([rr, cc], dtype=float)
            if q is None:  # already at the lowest cell of its neighbourhood: the goal
                break
            v = _bilinear(T, ok, q)
        p, value = q, v
        path.append((float(p[0]), float(p[1])))
    else:
        raise DataError(f"trace did not reach the goal within {max_steps} steps")
    if path[-1] != (float(goal[0]), float(goal[1])):
        path.append((float(goal[0]), float(goal[1])))
    return path
