"""Linear resampling of time-stamped streams (TRAL paper Sec. V-A).

The paper's proprioceptive sensors run at 5–100 Hz; "linear interpolation based on data
time-stamps is performed to ensure data frame rate to be consistent at 30 Hz". This module
is that interpolation, with the timestamp checks that make it safe. It sits at the bottom of
the package so that the simulator (which produces the streams) and the feature pipeline
(which consumes them) share one implementation.
"""

from __future__ import annotations

import numpy as np

from ._validation import as_float_matrix
from .errors import DataError


def check_timestamps(t: object, name: str = "t", *, min_len: int = 2) -> np.ndarray:
    """Return ``t`` as a finite, strictly increasing 1-D float array of at least ``min_len`` entries.

    Raises
    ------
    DataError
        If ``t`` is not 1-D, is too short, has NaN/Inf, or is not strictly increasing
        (the message gives the first offending index).
    """
    arr = as_float_matrix(t, name, ndim=1)
    if arr.shape[0] < min_len:
        raise DataError(f"{name} has {arr.shape[0]} timestamp(s); at least {min_len} are needed")
    dt = np.diff(arr)
    if np.any(dt <= 0):
        i = int(np.flatnonzero(dt <= 0)[0])
        kind = "duplicate" if dt[i] == 0 else "decreasing"
        raise DataError(f"{name} must be strictly increasing: {kind} timestamps at index {i}, {i + 1} "
                        f"({float(arr[i])!r}, {float(arr[i + 1])!r})")
    return arr


def check_stream(t: np.ndarray, values: object, name: str) -> np.ndarray:
    """Return ``values`` as a finite float ``(N,)`` or ``(N, k)`` array with one row per timestamp in ``t``."""
    v = np.asarray(values)
    arr = as_float_matrix(values, name, ndim=v.ndim if v.ndim in (1, 2) else 2)
    if arr.shape[0] != t.shape[0]:
        raise DataError(f"{name} has {arr.shape[0]} samples but its timestamps have {t.shape[0]}")
    return arr


def resample_linear(t_src: object, values: object, t_target: object) -> np.ndarray:
    """Resample a time series at new timestamps by linear interpolation.

    Parameters
    ----------
    t_src : array_like of shape (N,)
        Source timestamps (seconds), strictly increasing, N >= 2.
    values : array_like of shape (N,) or (N, k)
        Samples at ``t_src``.
    t_target : array_like of shape (M,)
        Where to evaluate; every entry must lie in ``[t_src[0], t_src[-1]]``. No
        extrapolation is done: a value outside the recorded interval would be invented.

    Returns
    -------
    ndarray of shape (M,) or (M, k)
        The interpolated samples (same as ``np.interp`` column by column).

    Raises
    ------
    DataError
        Non-monotone or duplicate source timestamps, length mismatch, NaN/Inf, or target
        timestamps outside the source interval.
    """
    ts = check_timestamps(t_src, "t_src")
    v = check_stream(ts, values, "values")
    try:
        tt = np.atleast_1d(np.asarray(t_target, dtype=np.float64))
    except (TypeError, ValueError) as exc:
        raise DataError(f"t_target must be numeric timestamps: {exc}") from None
    tt = as_float_matrix(tt, "t_target", ndim=1)
    lo, hi = ts[0], ts[-1]
    outside = (tt < lo) | (tt > hi)
    if np.any(outside):
        i = int(np.flatnonzero(outside)[0])
        raise DataError(f"t_target[{i}] = {float(tt[i])!r} is outside the source interval "
                        f"[{float(lo)!r}, {float(hi)!r}]; resample_linear does not extrapolate")
    # Left neighbour of each target; clipping makes t_src[-1] the right end of the last interval.
    i = np.clip(np.searchsorted(ts, tt, side="right") - 1, 0, ts.shape[0] - 2)
    w = (tt - ts[i]) / (ts[i + 1] - ts[i])
    if v.ndim == 2:
        w = w[:, None]
    return (1.0 - w) * v[i] + w * v[i + 1]


def uniform_grid(t: np.ndarray, rate_hz: float) -> np.ndarray:
    """Timestamps at ``rate_hz`` from ``t[0]`` that stay inside ``[t[0], t[-1]]`` (at least ``t[0]``)."""
    n = int(np.floor((t[-1] - t[0]) * rate_hz + 1e-9)) + 1
    # The tolerance that keeps a last sample landing on t[-1] may overshoot it by round-off.
    return np.minimum(t[0] + np.arange(n) / rate_hz, t[-1])
