"""Evaluation metrics of the three papers.

Each section holds the metrics of one paper; a metric validates its inputs and raises a
:class:`~convexterrain.errors.DataError` naming what is wrong.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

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


# ---------------------------------------------------------------------------------------------
# Positive/unlabelled traversability (PU paper Sec. V): precision, recall, specificity with the
# 8-neighbour false-positive rule.
# ---------------------------------------------------------------------------------------------


def traversability_counts(predicted: object, truth: object, observed: object | None = None) -> dict[str, int]:
    """TP, FP, TN, FN of a traversability map with the paper's false-positive rule (Sec. V-A).

    "A false positive was counted if and only if the inspected cell and all eight adjacent
    cells were classified as positive." A cell predicted traversable that is not, but has a
    neighbour classified not traversable (or not classified), is an *ignored* error: it is
    neither a false positive nor a true negative (the paper says only when it is a false
    positive; counting it as a true negative would reward a wrong answer). Neighbours outside
    the grid or not observed are not "classified as positive".

    Parameters
    ----------
    predicted, truth : array_like of bool (nx, ny)
        Classified traversable; ground-truth traversable.
    observed : array_like of bool (nx, ny), optional
        Cells that were classified (default all); the others are not counted.

    Returns
    -------
    dict
        ``tp, fp, tn, fn, ignored``.
    """
    p = np.asarray(predicted)
    t = np.asarray(truth)
    o = np.ones(p.shape, dtype=bool) if observed is None else np.asarray(observed)
    if p.ndim != 2 or p.shape != t.shape or p.shape != o.shape:
        raise DataError(f"predicted, truth and observed must be 2-D grids of one shape, got {p.shape}, {t.shape}, "
                        f"{o.shape}")
    for name, a in (("predicted", p), ("truth", t), ("observed", o)):
        if a.dtype != bool:
            raise DataError(f"{name} must be a boolean grid, got dtype {a.dtype}")
    pos = p & o
    # All eight neighbours (and the cell) positive: an erosion with a 3 × 3 block, cells
    # outside the grid counting as not positive.
    block = ndimage.binary_erosion(pos, structure=np.ones((3, 3), dtype=bool), border_value=0)
    wrong = pos & ~t
    return {
        "tp": int((pos & t).sum()),
        "fp": int((wrong & block).sum()),
        "ignored": int((wrong & ~block).sum()),
        "tn": int((o & ~p & ~t).sum()),
        "fn": int((o & ~p & t).sum()),
    }


def precision_recall_specificity(counts: dict[str, int]) -> dict[str, float]:
    """Precision TP/(TP+FP), recall TP/(TP+FN), specificity TN/(TN+FP); NaN when undefined."""

    def ratio(a: int, b: int) -> float:
        return a / b if b else float("nan")

    tp, fp, tn, fn = counts["tp"], counts["fp"], counts["tn"], counts["fn"]
    return {"precision": ratio(tp, tp + fp), "recall": ratio(tp, tp + fn), "specificity": ratio(tn, tn + fp)}
