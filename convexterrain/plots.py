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
tral-runs      ``reproduce tral`` ``runs.csv`` (per test run scores)     box plots of RMSE and ER per
                                                                         method, the paper's mean ± std
                                                                         beside them (Tables I-II)
pu-maps        ``reproduce pu`` ``maps.npz``                             traversability maps: truth,
                                                                         PNB and POS per track
rtile          ``reproduce rtile`` ``results.json``                      planned paths (default and
                                                                         RTILE) and prediction maps
============== ========================================================= ==========================

Each drawer returns the numbers it drew, so tests can check the figure shows the file.
"""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path

import numpy as np

from ._io import atomic_write
from .errors import DataError

KINDS = ("sweep", "convergence", "model", "predictions", "tral-runs", "pu-maps", "rtile")
#: Columns of the TRAL reproduction's per-run scores (paper_repro/tral/results/runs.csv).
TRAL_RUNS_COLUMNS = ("protocol", "fold", "held_out", "method", "run", "terrain", "rmse", "er_percent")


def detect_kind(path: Path) -> str:
    """Which kind of results file ``path`` is (see the module docstring)."""
    if not path.is_file():
        raise DataError(f"no results file at {path}")
    if path.suffix == ".npz":
        try:
            with np.load(path, allow_pickle=False) as z:
                names = set(z.files)
        except Exception as exc:  # any unreadable archive is the same user error
            raise DataError(f"{path}: not a readable .npz archive ({type(exc).__name__}: {exc})") from None
        if "metadata" in names:
            return "model"
        if any(n.endswith("_ij") for n in names):
            return "pu-maps"
        raise DataError(f"{path}: an .npz that is neither a model file nor PU maps (members {sorted(names)[:6]})")
    if path.suffix == ".json":
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise DataError(f"{path}: not valid JSON ({exc})") from None
        if isinstance(doc, dict) and {"test3", "test4"} & set(doc):
            return "rtile"
        raise DataError(f"{path}: not a results file that convexterrain plot knows (a JSON without test3 or test4)")
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            header = next(csv.reader(fh), [])
    except (UnicodeDecodeError, csv.Error) as exc:
        raise DataError(f"{path}: not a CSV results file ({exc})") from None
    if header[:1] == ["task_id"]:
        return "sweep"
    if {"problem", "solver", "iteration", "gap"} <= set(header):
        return "convergence"
    if header[:3] == ["row", "run_id", "terrain"]:
        return "predictions"
    if tuple(header) == TRAL_RUNS_COLUMNS:
        return "tral-runs"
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
    if not hasattr(m.estimator, "modality_importance_"):
        raise DataError(f"{path}: a {m.metadata['estimator']} model has no modality importance (Fig. 6 is TRAL's)")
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
            ax.scatter(idx[sel], values[sel, k], s=6, color=colours(j % 10), label=name or "no terrain predicted")
        ax.set_ylabel(controls[k], fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(title="predicted terrain", fontsize=7, ncol=min(5, len(names)))
    axes[-1, 0].set_xlabel("row")
    fig.suptitle(f"predictions ({path.name})", fontsize=10)
    fig.tight_layout()
    return _save(fig, out), {"controls": controls, "values": values, "terrains": names}


def _float(value: str, path: Path, what: str) -> float:
    try:
        v = float(value)
    except ValueError:
        raise DataError(f"{path}: {what} {value!r} is not a number") from None
    if not np.isfinite(v):
        raise DataError(f"{path}: {what} is {value}")
    return v


def _paper_numbers(path: Path) -> dict[tuple[str, str], tuple[float, float, float, float]]:
    """(protocol, method) -> (rmse mean, std, ER mean, std) from ``paper_numbers.csv`` beside the runs file."""
    beside = path.with_name("paper_numbers.csv")
    if not beside.is_file():
        return {}
    with open(beside, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    keys = ("rmse_mean", "rmse_std", "er_percent_mean", "er_percent_std")
    try:
        return {(r["protocol"], r["method"]): tuple(_float(r[k], beside, k) for k in keys) for r in rows}
    except KeyError as exc:
        raise DataError(f"{beside}: no column {exc}") from None


def plot_tral_runs(path: Path, out: Path) -> tuple[Path, dict]:
    """Box plots over test runs of each method's RMSE and ER (TRAL paper Tables I-II, Sec. V-C/D), with the
    paper's mean ± std drawn beside each box when ``paper_numbers.csv`` is in the same folder."""
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        raise DataError(f"{path}: no per-run scores")
    scores: dict[str, dict[str, dict[str, list[float]]]] = {}
    for k, r in enumerate(rows, start=2):
        m = scores.setdefault(r["protocol"], {}).setdefault(r["method"], {"rmse": [], "er_percent": []})
        m["rmse"].append(_float(r["rmse"], path, f"line {k}: rmse"))
        m["er_percent"].append(_float(r["er_percent"], path, f"line {k}: er_percent"))
    paper = _paper_numbers(path)
    known = ("familiar", "unfamiliar")
    protocols = [p for p in known if p in scores] + sorted(set(scores) - set(known))
    plt = _pyplot()
    fig, axes = plt.subplots(2, len(protocols), figsize=(6.5 * len(protocols), 7.5), squeeze=False)
    for col, protocol in enumerate(protocols):
        methods = list(scores[protocol])  # the file's order: baselines first, then the TRAL variants
        x = np.arange(1, len(methods) + 1)
        for row, (metric, label, offset) in enumerate((("rmse", "RMSE of v (m/s)", 0), ("er_percent", "ER (%)", 2))):
            ax = axes[row, col]
            ax.boxplot([scores[protocol][m][metric] for m in methods], positions=x - 0.15, widths=0.25)
            ref = [paper.get((protocol, m)) for m in methods]
            have = [i for i, v in enumerate(ref) if v is not None]
            if have:
                ax.errorbar(x[have] + 0.2, [ref[i][offset] for i in have], yerr=[ref[i][offset + 1] for i in have],
                            fmt="s", color="tab:red", ms=4, capsize=3, label="paper: mean ± std")
                ax.legend(fontsize=8, loc="upper right")
            ax.set_xticks(x, methods, rotation=25, ha="right", fontsize=8)
            ax.set_ylabel(label)
            ax.grid(True, axis="y", alpha=0.3)
            if row == 0:
                n = len(next(iter(scores[protocol].values()))["rmse"])
                ax.set_title(f"{protocol} terrains ({n} test runs per method)", fontsize=10)
    fig.suptitle(f"TRAL Sec. V: per-run scores ({path.name}); boxes ours, squares the paper's", fontsize=10)
    fig.tight_layout()
    drawn = {"protocols": protocols, "methods": {p: list(scores[p]) for p in protocols}, "scores": scores,
             "paper": paper}
    return _save(fig, out), drawn


def read_pu_maps(path: str | os.PathLike) -> dict[str, dict[str, np.ndarray]]:
    """The tracks of a PU ``maps.npz``: route -> {"ij", "truth", classifier name -> p(traversable)}, checked
    (never unpickles; a damaged file is a :class:`DataError`)."""
    path = Path(path)
    try:
        _check_uncompressed(path)
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except DataError:
        raise
    except Exception as exc:  # zip, npy header or pickle refusal: all the same bad file
        raise DataError(f"{path}: not a readable .npz of maps ({type(exc).__name__}: {exc})") from None
    raw = sorted(k for k, v in arrays.items() if not isinstance(v, np.ndarray))
    if raw:
        raise DataError(f"{path}: member(s) {raw} are not numpy arrays")
    out = {}
    for key in sorted(k for k in arrays if k.endswith("_ij")):
        route = key[:-3]
        ij = arrays[key]
        if ij.ndim != 2 or ij.shape[1] != 2 or ij.dtype.kind not in "iu" or ij.shape[0] == 0:
            raise DataError(f"{path}: {key} must be a non-empty (n, 2) integer array of cells, got {ij.dtype} "
                            f"{ij.shape}")
        span = ij.max(axis=0) - ij.min(axis=0) + 1
        if np.any(span > 4096):  # a local map is 20 m at 0.5 m; a damaged file must not allocate gigabytes
            raise DataError(f"{path}: {key} spans {span.tolist()} cells")
        n = ij.shape[0]
        track = {"ij": ij}
        for name, arr in arrays.items():
            if not name.startswith(route + "_") or name == key or name in (route + "_labelled", route + "_aerial"):
                continue
            label = name[len(route) + 1:]
            if arr.shape != (n,) or arr.dtype.kind not in "bf":
                raise DataError(f"{path}: {name} must be ({n},) booleans or probabilities, got {arr.dtype} {arr.shape}")
            v = arr.astype(float)
            if not np.all((v >= 0) & (v <= 1)):
                raise DataError(f"{path}: {name} has values outside [0, 1]")
            track[label] = v
        if "truth" not in track:
            raise DataError(f"{path}: track {route} has no {route}_truth")
        out[route] = track
    if not out:
        raise DataError(f"{path}: no traversability map (no *_ij member)")
    return out


def _check_uncompressed(path: Path) -> None:
    from .data.dataset import MAX_LOAD_BYTES, _check_uncompressed_size

    _check_uncompressed_size(path, MAX_LOAD_BYTES)


def plot_pu_maps(path: Path, out: Path) -> tuple[Path, dict]:
    """Traversability maps of the PU reproduction (PU paper Figs. 4-5): for each drawn local map the ground
    truth and each classifier's decision p(traversable) > 0.5, green traversable, red not, white unobserved."""
    routes = read_pu_maps(path)
    width = max(len(t) - 1 for t in routes.values())
    plt = _pyplot()
    fig, axes = plt.subplots(len(routes), width, figsize=(3.8 * width, 3.8 * len(routes)), squeeze=False)
    drawn: dict = {"routes": list(routes), "traversable_fraction": {}}
    for row, (route, track) in enumerate(routes.items()):
        ij = track["ij"]
        lo = ij.min(axis=0)
        shape = tuple(ij.max(axis=0) - lo + 1)
        names = ["truth"] + [k for k in track if k not in ("ij", "truth")]
        drawn["traversable_fraction"][route] = {}
        for col, name in enumerate(names):
            yes = track[name] > 0.5
            rgb = np.ones(shape + (3,))
            rgb[ij[:, 0] - lo[0], ij[:, 1] - lo[1]] = np.where(yes[:, None], (0.2, 0.7, 0.2), (0.85, 0.2, 0.2))
            ax = axes[row, col]
            ax.imshow(rgb.transpose(1, 0, 2), origin="lower")
            agree = "" if name == "truth" else f", {np.mean(yes == (track['truth'] > 0.5)):.0%} agree with truth"
            ax.set_title(f"{route}: {name}{agree}", fontsize=9)
            ax.set_xticks([])
            ax.set_yticks([])
            drawn["traversable_fraction"][route][name] = float(np.mean(yes))
        for col in range(len(names), width):
            axes[row, col].axis("off")
    fig.suptitle(f"traversability maps ({path.name}); green: traversable, red: not, white: unobserved",
                 fontsize=10)
    fig.tight_layout()
    return _save(fig, out), drawn


def _points(value: object, what: str, path: Path) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise DataError(f"{path}: {what} is not an array of numbers") from None
    if a.ndim != 2 or a.size == 0 or not np.all(np.isfinite(a)):
        raise DataError(f"{path}: {what} must be a non-empty finite 2-D array, got shape {a.shape}")
    return a


#: Largest results JSON read (the committed full RTILE run is about 1 MB).
MAX_JSON_BYTES = 256 * 2**20


def read_rtile_results(path: str | os.PathLike) -> dict:
    """The checked content of an RTILE ``results.json``: per test, the ``default`` and ``rtile`` paths
    ((k, 2) arrays, metres), the last RTILE run's ``prediction_map`` (2-D array or None) and the ``layout``
    (``patches`` as (x0, x1, y0, y1) rows, ``area``, ``map_extent``; absent in files written before it was
    saved). Raises :class:`DataError` naming what is wrong."""
    path = Path(path)
    if path.stat().st_size > MAX_JSON_BYTES:
        raise DataError(f"{path}: {path.stat().st_size} bytes, more than the {MAX_JSON_BYTES} read")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise DataError(f"{path}: not valid JSON ({type(exc).__name__})") from None
    if not isinstance(doc, dict) or not {"test3", "test4"} & set(doc):
        raise DataError(f"{path}: not an RTILE results file (no test3 / test4)")
    layout = doc.get("layout") or {}
    if not isinstance(layout, dict):
        raise DataError(f"{path}: layout must be an object")
    out = {}
    for test in (t for t in ("test3", "test4") if t in doc):
        runs, lay = doc[test], layout.get(test) or {}
        if not isinstance(runs, dict) or not all(isinstance(runs.get(k), list) for k in ("default", "rtile")):
            raise DataError(f"{path}: {test} must hold the lists 'default' and 'rtile'")
        if not isinstance(lay, dict):
            raise DataError(f"{path}: layout.{test} must be an object")
        entry: dict = {"prediction_map": None, "layout": {}}
        for kind in ("default", "rtile"):
            entry[kind] = []
            for i, r in enumerate(runs[kind]):
                p = _points(r.get("path") if isinstance(r, dict) else None, f"{test}.{kind}[{i}].path", path)
                if p.shape[1] != 2:
                    raise DataError(f"{path}: {test}.{kind}[{i}].path must be (k, 2) positions, got {p.shape}")
                entry[kind].append(p)
        last = runs["rtile"][-1] if runs["rtile"] else {}
        if "prediction_map" in last:
            entry["prediction_map"] = _points(last["prediction_map"], f"{test}.rtile[-1].prediction_map", path)
        if lay.get("patches") is not None:
            patches = _points(lay["patches"], f"layout.{test}.patches", path)
            if patches.shape[1] != 4:
                raise DataError(f"{path}: layout.{test}.patches must be (x0, x1, y0, y1) rows")
            entry["layout"]["patches"] = patches
        for key in ("area", "map_extent"):
            if lay.get(key) is not None:
                box = _points([lay[key]], f"layout.{test}.{key}", path)
                if box.shape != (1, 4) or box[0, 0] >= box[0, 1] or box[0, 2] >= box[0, 3]:
                    raise DataError(f"{path}: layout.{test}.{key} must be x0 < x1, y0 < y1")
                entry["layout"][key] = box[0]
        out[test] = entry
    return out


def plot_rtile(path: Path, out: Path) -> tuple[Path, dict]:
    """RTILE Tests 3 and 4 (RTILE paper Figs. 18-21): the default (straight) and RTILE paths of every
    repetition, and the last RTILE run's prediction map (Σ r_p per G_l cell). Patches of carpet / grass and
    the map's metric extent come from the file's ``layout`` (written by ``reproduce rtile``); a file without
    it is drawn in cell indices."""
    res = read_rtile_results(path)
    plt = _pyplot()
    from matplotlib.patches import Rectangle

    fig, axes = plt.subplots(len(res), 2, figsize=(14, 4.6 * len(res)), squeeze=False)
    drawn: dict = {"tests": list(res), "paths": {}, "map_shape": {}}
    for row, (test, entry) in enumerate(res.items()):
        lay = entry["layout"]
        patches = lay.get("patches", np.zeros((0, 4)))
        ax = axes[row, 0]
        for x0, x1, y0, y1 in patches:
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, color="tab:green", alpha=0.25, lw=0))
        drawn["paths"][test] = {}
        for kind, colour in (("default", "tab:red"), ("rtile", "tab:blue")):
            for i, p in enumerate(entry[kind]):
                ax.plot(p[:, 0], p[:, 1], color=colour, lw=1, label=f"{kind} ({len(entry[kind])} runs)" if i == 0
                        else None)
            drawn["paths"][test][kind] = len(entry[kind])
        if "area" in lay:
            ax.set_xlim(*lay["area"][:2])
            ax.set_ylim(*lay["area"][2:])
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(f"{test}: planned paths; green: carpet / grass", fontsize=9)
        if any(entry[k] for k in ("default", "rtile")):
            ax.legend(fontsize=8, loc="lower right")
        ax = axes[row, 1]
        lam = entry["prediction_map"]
        if lam is None:
            ax.axis("off")
            continue
        extent = lay.get("map_extent")
        vmax = max(float(np.abs(lam).max()), 1e-9)
        im = ax.imshow(lam.T, origin="lower", cmap="BrBG", vmin=-vmax, vmax=vmax,
                       extent=None if extent is None else tuple(extent))
        for x0, x1, y0, y1 in patches if extent is not None else ():
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ec="k", lw=0.8, ls="--"))
        ax.set_xlabel("x [m]" if extent is not None else "G_l cell i")
        ax.set_ylabel("y [m]" if extent is not None else "G_l cell j")
        ax.set_title(f"{test}: prediction map of the last RTILE run (Σ r_p per G_l cell)", fontsize=9)
        fig.colorbar(im, ax=ax, shrink=0.8)
        drawn["map_shape"][test] = lam.shape
    fig.suptitle(f"RTILE Tests 3-4 ({path.name})", fontsize=10)
    fig.tight_layout()
    return _save(fig, out), drawn


def plot_results(path: str | os.PathLike, out: str | os.PathLike | None = None,
                 kind: str | None = None) -> tuple[Path, dict]:
    """Draw the figure of a results file to ``out`` (default: beside it, ``.png``).

    Returns
    -------
    (Path, dict)
        The PNG written and the numbers drawn.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(f"no results file at {path}")
    kind = kind or detect_kind(path)
    if kind not in KINDS:
        raise DataError(f"unknown plot kind {kind!r}; choose one of {', '.join(KINDS)}")
    out = Path(out) if out else path.with_name(path.stem + (".importance" if kind == "model" else "") + ".png")
    if kind == "convergence":
        from .verification.study import plot_from_csv

        return plot_from_csv(path, out), {}
    drawers = {"sweep": plot_sweep, "model": plot_model, "predictions": plot_predictions, "tral-runs": plot_tral_runs,
               "pu-maps": plot_pu_maps, "rtile": plot_rtile}
    try:
        return drawers[kind](path, out)
    except DataError:
        raise
    except (KeyError, TypeError, ValueError, AttributeError, IndexError, OSError, UnicodeDecodeError, csv.Error,
            json.JSONDecodeError) as exc:  # a file of the wrong kind for --kind, or damaged: one clear line
        raise DataError(f"{path}: cannot draw it as {kind!r} ({type(exc).__name__}: {exc})") from None
