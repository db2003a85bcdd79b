"""Evaluation metrics of the three papers.

Each section holds the metrics of one paper; a metric validates its inputs and raises a
:class:`~convexterrain.errors.DataError` naming what is wrong.
"""

from __future__ import annotations

import numpy as np

from ._validation import as_float_matrix
from .errors import DataError

# ---------------------------------------------------------------------------------------
# TRAL, Sec. V-C: RMSE and error ratio (ER) of a control, per test run
# ---------------------------------------------------------------------------------------

#: Floor (in the control's unit, m/s for ground velocity) on |y_t| in the denominator of the
#: error ratio. The paper divides by the control magnitude without saying what happens near
#: zero; a floor keeps ER finite when the expert stops. On the simulated runs the smallest
#: |ground velocity| is about 0.18 m/s, so the floor is never active there.
ER_FLOOR = 1e-2


def _pair(y_true: object, y_pred: object) -> tuple[np.ndarray, np.ndarray]:
    """Two 1-D float vectors of one length (a single-column 2-D input is accepted)."""
    out = []
    for a, name in ((y_true, "y_true"), (y_pred, "y_pred")):
        arr = np.asarray(a)
        if arr.ndim == 2 and arr.shape[1] == 1:
            arr = arr[:, 0]
        out.append(as_float_matrix(arr, name, ndim=1))
    if out[0].shape != out[1].shape:
        raise DataError(f"y_true has {out[0].size} values but y_pred has {out[1].size}")
    return out[0], out[1]


def rmse(y_true: object, y_pred: object) -> float:
    """Root mean square error ``sqrt(mean_t (ŷ_t − y_t)²)`` (TRAL Sec. V-C).

    Parameters
    ----------
    y_true, y_pred : (n,) arrays of one control (e.g. ground velocity in m/s).
    """
    yt, yp = _pair(y_true, y_pred)
    return float(np.sqrt(np.mean((yp - yt) ** 2)))


def error_ratio(y_true: object, y_pred: object, floor: float = ER_FLOOR) -> float:
    """Error ratio ``mean_t |ŷ_t − y_t| / max(|y_t|, floor)`` as a fraction (TRAL Sec. V-C).

    The paper defines ER as "the average of the ratio of the deviation magnitude over the
    control magnitude" and reports it in percent; multiply by 100 for its tables.

    Parameters
    ----------
    y_true, y_pred : (n,) arrays of one control.
    floor : float
        Lower bound on the denominator, see :data:`ER_FLOOR`.
    """
    yt, yp = _pair(y_true, y_pred)
    if not (np.isfinite(floor) and floor > 0):
        raise DataError(f"floor must be a positive finite number, got {floor!r}")
    return float(np.mean(np.abs(yp - yt) / np.maximum(np.abs(yt), floor)))


def per_run_scores(y_true: object, y_pred: object, run_ids: object) -> dict[int, tuple[float, float]]:
    """RMSE and ER of every run: ``{run_id: (rmse, er)}`` (the paper scores each test run).

    Parameters
    ----------
    y_true, y_pred : (n,) arrays of one control.
    run_ids : (n,) integer run id of each sample.
    """
    yt, yp = _pair(y_true, y_pred)
    runs = np.asarray(run_ids)
    if runs.shape != yt.shape or runs.dtype.kind not in "iu":
        raise DataError(f"run_ids must be integers of shape {yt.shape}, got {runs.dtype} {runs.shape}")
    return {int(r): (rmse(yt[runs == r], yp[runs == r]), error_ratio(yt[runs == r], yp[runs == r]))
            for r in np.unique(runs)}
