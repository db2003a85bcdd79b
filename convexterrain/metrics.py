"""Evaluation measures.

Sections: positive/unlabelled traversability (PU paper Sec. V). Other measures (RMSE and
error ratios of the TRAL reproduction) are kept in their own section.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from .errors import DataError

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
