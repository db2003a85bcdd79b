"""Figures drawn from saved results files (never from a live computation).

:func:`plot_results` recognises the file and draws:

============== ========================================================= ==========================
file           what it is                                                figure
============== ========================================================= ==========================
sweep CSV      ``convexterrain sweep`` results (column ``task_id``)       box plots of test RMSE and
                                                                         terrain accuracy per (λ1, λ2)
convergence    ``verification/convergence_study.py`` CSV (``gap``)        gap vs iteration and time
model ``.npz`` ``convexterrain fit --save`` model file                    modality importance (Fig. 6)
predictions    ``convexterrain predict --out`` CSV (``row, run_id``)      predicted controls per row,
                                                                         shaded by predicted terrain
============== ========================================================= ==========================

Each drawer returns the numbers it drew, so tests can check the figure shows the file.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np

from ._io import atomic_write
from .errors import DataError

KINDS = ("sweep", "convergence", "model", "predictions")


def detect_kind(path: Path) -> str:
    """Which kind of results file ``path`` is (see the module docstring)."""
    if not path.is_file():
        raise DataError(f"no results file at {path}")
    if path.suffix == ".npz":
        return "model"
    with open(path, newline="", encoding="utf-8") as fh:
        header = next(csv.reader(fh), [])
    if header[:1] == ["task_id"]:
        return "sweep"
    if {"problem", "solver", "iteration", "gap"} <= set(header):
        return "convergence"
    if header[:3] == ["row", "run_id", "terrain"]:
        return "predictions"
    raise DataError(f"{path}: not a results file that convexterrain plot knows (header {','.join(header[:6])}...)")


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, out: Path) -> Path:
    plt = _pyplot()
    try:
        return atomic_write(out, lambda fh: fig.savefig(fh, dpi=120, format="png"), binary=True)
    finally:
        plt.close(fig)


def plot_sweep(path: Path, out: Path) -> tuple[Path, dict]:
    """Box plots over folds × seeds of the test RMSE and terrain accuracy of each method and (λ1, λ2)."""
    from .sweep import read_results

    rows = [r for r in read_results(path) if r["status"] == "ok"]
    if not rows:
        raise DataError(f"{path}: no finished task to plot")
    groups: dict[tuple, dict[str, list]] = {}
    for r in rows:
        g = groups.setdefault((r["method"], r["lam1"], r["lam2"]), {"rmse": [], "terrain_accuracy": []})
        g["rmse"].append(r["rmse"])
        if r.get("terrain_accuracy") is not None:
            g["terrain_accuracy"].append(r["terrain_accuracy"])
    keys = sorted(groups)
    plt = _pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(max(6.0, 0.7 * len(keys) + 2), 7), sharex=True)
    labels = [f"{m}\nλ1={a:g} λ2={b:g}" for m, a, b in keys]
    for ax, metric, ylabel in ((axes[0], "rmse", "test RMSE of the controls"),
                               (axes[1], "terrain_accuracy", "test terrain accuracy")):
        data = [groups[k][metric] or [np.nan] for k in keys]
        ax.boxplot(data)
        ax.set_xticks(np.arange(1, len(keys) + 1), labels)  # (boxplot's own label keyword changed name in 3.9)
        ax.set_ylabel(ylabel)
        ax.grid(True, axis="y", alpha=0.3)
    axes[1].tick_params(axis="x", labelsize=7)
    fig.suptitle(f"sweep: {len(rows)} tasks, folds split by run ({path.name})", fontsize=10)
    fig.tight_layout()
    return _save(fig, out), {"groups": keys, "rmse": [groups[k]["rmse"] for k in keys]}


def importance_bars(ax, names: list[str], terrain: np.ndarray, behavior: np.ndarray) -> None:
    """Fig. 6 on ``ax``: normalised modality importance for terrain classification and behaviour
    generation side by side (docs/mathematics.md §8). Used for a model file and by the TRAL
    reproduction."""
    x = np.arange(len(names))
    ax.bar(x - 0.2, terrain, 0.4, label="terrain classification (Σ_i ‖v_i^j‖)")
    ax.bar(x + 0.2, behavior, 0.4, label="behaviour generation (‖V^j U‖_F)")
    ax.set_xticks(x, names, rotation=30, ha="right")
    ax.set_ylabel("normalised importance")
    ax.legend(fontsize=8)
    ax.grid(True, axis="y", alpha=0.3)


def plot_model(path: Path, out: Path) -> tuple[Path, dict]:
    """Modality importance of a saved model (TRAL paper Fig. 6; docs/mathematics.md §8)."""
    from .model_io import load_model

    m = load_model(path)
    imp = m.estimator.modality_importance_
    names = m.modality_names or [f"m{k}" for k in range(len(imp["terrain"]))]
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(max(6.0, 0.6 * len(names) + 2), 4))
    importance_bars(ax, names, imp["terrain"], imp["behavior"])
    ax.set_title(f"modality importance of {m.estimator!r} ({path.name})", fontsize=10)
    fig.tight_layout()
    return _save(fig, out), {"modalities": names, "terrain": imp["terrain"], "behavior": imp["behavior"]}


def plot_predictions(path: Path, out: Path) -> tuple[Path, dict]:
    """Predicted controls along the rows of a ``predict --out`` CSV, shaded by predicted terrain."""
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        raise DataError(f"{path}: no predictions")
    controls = [c for c in rows[0] if c not in ("row", "run_id", "terrain")]
    try:
        values = np.array([[float(r[c]) for c in controls] for r in rows])
    except ValueError as exc:
        raise DataError(f"{path}: non-numeric prediction ({exc})") from None
    terrain = [r["terrain"] for r in rows]
    names = list(dict.fromkeys(terrain))
    plt = _pyplot()
    fig, axes = plt.subplots(len(controls), 1, figsize=(9, 2.4 * len(controls) + 0.6), sharex=True, squeeze=False)
    colours = plt.get_cmap("tab10")
    idx = np.arange(len(rows))
    for ax, k in zip(axes[:, 0], range(len(controls))):
        for j, name in enumerate(names):
            sel = np.array([t == name for t in terrain])
            ax.scatter(idx[sel], values[sel, k], s=6, color=colours(j % 10), label=name)
        ax.set_ylabel(controls[k], fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(title="predicted terrain", fontsize=7, ncol=min(5, len(names)))
    axes[-1, 0].set_xlabel("row")
    fig.suptitle(f"predictions ({path.name})", fontsize=10)
    fig.tight_layout()
    return _save(fig, out), {"controls": controls, "values": values, "terrains": names}


def plot_results(path: str | os.PathLike, out: str | os.PathLike | None = None,
                 kind: str | None = None) -> tuple[Path, dict]:
    """Draw the figure of a results file to ``out`` (default: beside it, ``.png``).

    Returns
    -------
    (Path, dict)
        The PNG written and the numbers drawn.
    """
    path = Path(path)
    kind = kind or detect_kind(path)
    if kind not in KINDS:
        raise DataError(f"unknown plot kind {kind!r}; choose one of {', '.join(KINDS)}")
    out = Path(out) if out else path.with_name(path.stem + (".importance" if kind == "model" else "") + ".png")
    if kind == "convergence":
        from .verification.study import plot_from_csv

        return plot_from_csv(path, out), {}
    return {"sweep": plot_sweep, "model": plot_model, "predictions": plot_predictions}[kind](path, out)
