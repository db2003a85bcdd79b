"""The TRAL difficulty sweep: the Sec. V protocols at each level of :mod:`.tral_difficulty`.

Each level's dataset is simulated with that level's
:class:`~convexterrain.sim.conditions.SensingConditions` and cached like the default
dataset (:mod:`.cache`); every method of :data:`.tral_difficulty.METHODS` is then run
through the same folds, scaling and validation as Tables I and II (:func:`.tral_protocol.run_fold`).
Results: ``sweep_runs.csv`` (RMSE and ER of every test run, with its level),
``sweep.csv`` (mean RMSE per level, protocol and method) and ``sweep.png``.
"""

from __future__ import annotations

import hashlib
import json
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict
from pathlib import Path

import numpy as np
from tqdm import tqdm

from .._io import atomic_write
from ..data import TerrainDataset
from .cache import cache_dir, cached_dataset
from .checkpoint import Checkpoint
from .terrain_dataset import SIM_VERSION, _mp_context, default_jobs, simulate_dataset
from .tral_difficulty import DATASET, LEVELS, QUICK_COLUMNS, QUICK_DATASET, QUICK_LEVELS
from .tral_difficulty import METHODS as SWEEP_METHODS
from .tral_outputs import LABELS, TABLE_ROWS, read_csv, write_csv
from .tral_paper import METHODS
from .tral_protocol import FoldResult, Split, TRALConfig, iter_splits, run_fold
from .tral_reference import ORACLES
from .tral_stats import paired_table


def sweep_dataset(level: int, quick: bool = False, progress: bool = True, n_jobs: int | None = None) -> TerrainDataset:
    """The dataset of a difficulty level (:data:`.tral_difficulty.DATASET`, or the quick one), cached."""
    spec = dict(QUICK_DATASET if quick else DATASET)
    cond = LEVELS[level]
    key = json.dumps({**spec, "conditions": cond.as_dict()}, sort_keys=True)
    path = cache_dir() / f"tral-sweep-v{SIM_VERSION}-{hashlib.sha256(key.encode()).hexdigest()[:16]}.npz"
    # The default conditions leave no trace in the meta (the default simulator, bit for bit).
    match = {k: v for k, v in spec.items() if k != "terrains"}
    match["conditions"] = None if cond.is_default else cond.as_dict()
    ds = cached_dataset(path, match, lambda: simulate_dataset(
        **spec, conditions=cond, progress=progress, n_jobs=n_jobs or default_jobs()))
    if quick:
        from .tral import quick_dataset  # tral.py imports this module

        mixed = ds.meta.get("mixed_runs")
        ds = quick_dataset(ds, spec["runs_per_terrain"], QUICK_COLUMNS)
        ds.meta["mixed_runs"] = mixed
    return ds


def without_held_out_patches(ds: TerrainDataset, split: Split) -> Split:
    """An unfamiliar split without the training runs that cross patches of the held-out terrain.

    A mixed run (``meta["mixed_runs"]``: run id -> partner terrain) keeps its dominant
    terrain's label; training on one whose patches are of the held-out terrain would show
    that terrain to the learner, which the unfamiliar protocol forbids.
    """
    mixed = ds.meta.get("mixed_runs") or {}
    if not split.held_out or not mixed:
        return split
    leaking = [int(r) for r, partner in mixed.items() if partner == split.held_out]
    train = split.train & ~np.isin(ds.run_ids, leaking)
    return Split(split.protocol, split.fold, train, split.test, split.held_out)


def difficulty_manifest(quick: bool) -> dict:
    """The sweep's settings as the manifest records them."""
    levels = QUICK_LEVELS if quick else range(len(LEVELS))
    spec = QUICK_DATASET if quick else DATASET
    return {"levels": {k: LEVELS[k].as_dict() for k in levels}, "dataset": spec, "methods": list(SWEEP_METHODS),
            "settings_module": "convexterrain/repro/tral_difficulty.py"}


def sweep_tasks(quick: bool, n_folds: int, seed: int) -> list[tuple[int, Split]]:
    """(level, split) of every fold of the sweep (``--quick``: its two levels, two folds each)."""
    out = []
    for level in (QUICK_LEVELS if quick else range(len(LEVELS))):
        ds = sweep_dataset(level, quick, progress=False)
        splits = list(iter_splits(ds, n_folds, seed, 2 if quick else None))
        out += [(level, without_held_out_patches(ds, sp)) for sp in splits]
    return out


def run_sweep_fold(level: int, split: Split, quick: bool, cfg: TRALConfig, seed: int) -> FoldResult:
    """Every sweep method (:data:`.tral_difficulty.METHODS`) on one fold of one level."""
    ds = sweep_dataset(level, quick, progress=False)
    methods = tuple(m for m in SWEEP_METHODS if split.protocol == "familiar" or m not in ORACLES)
    res = run_fold(ds, split, methods, cfg, seed)
    for rows in (res.runs, res.fits):
        for r in rows:
            r["level"] = level
    return res


def run_sweep(out: Path, quick: bool, cfg: TRALConfig, n_folds: int, seed: int, jobs: int = 1,
              quiet: bool = False, ckpt: Checkpoint | None = None) -> None:
    """Every fold of every level; ``sweep_runs.csv`` / ``sweep_fits.csv`` are rewritten after each fold.

    With ``ckpt`` each finished fold is also a checkpoint unit (``sweep-LEVEL-PROTOCOL-FOLD``),
    so a rerun of an interrupted sweep computes only the folds it had not finished.
    """
    tasks = sweep_tasks(quick, n_folds, seed)
    keys = [f"sweep-{lv}-{sp.protocol}-{sp.fold}" for lv, sp in tasks]
    done: dict[int, FoldResult] = {}
    if ckpt is not None:
        done = {i: FoldResult(**ckpt.load(k)[0]) for i, k in enumerate(keys) if k in ckpt}

    def finished(i: int, res: FoldResult) -> None:
        # Kept as a resumed run will load it, so an interrupted and an uninterrupted sweep write the same files.
        done[i] = res if ckpt is None else FoldResult(**ckpt.save(keys[i], asdict(res))[0])
        write_csv(out / "sweep_runs.csv", [r for j in sorted(done) for r in done[j].runs])
        write_csv(out / "sweep_fits.csv", [f for j in sorted(done) for f in done[j].fits])
        bar.update()

    todo = [i for i in range(len(tasks)) if i not in done]
    with tqdm(total=len(tasks), initial=len(done), desc="difficulty sweep", unit="fold", disable=quiet) as bar:
        if jobs > 1 and len(todo) > 1:
            with ProcessPoolExecutor(max_workers=jobs, mp_context=_mp_context()) as pool:
                futures = {pool.submit(run_sweep_fold, *tasks[i], quick, cfg, seed): i for i in todo}
                for fut in as_completed(futures):
                    finished(futures[fut], fut.result())
        else:
            for i in todo:
                finished(i, run_sweep_fold(*tasks[i], quick, cfg, seed))


def sweep_paired(out: Path) -> list[dict]:
    """``sweep_paired.csv``: at each level and protocol, every pair of methods (Holm within the level)."""
    runs = read_csv(out / "sweep_runs.csv")
    rows = []
    for level in sorted({int(r["level"]) for r in runs}):
        mine = [r for r in runs if int(r["level"]) == level]
        for protocol in ("familiar", "unfamiliar"):
            rows += [{"level": level, **r} for r in paired_table(mine, protocol, list(TABLE_ROWS))]
    write_csv(out / "sweep_paired.csv", rows)
    return rows


def summarise_sweep(out: Path) -> list[dict]:
    """``sweep.csv``: mean per-run RMSE (and its bootstrap 95 % interval) per level, protocol and method."""
    runs = read_csv(out / "sweep_runs.csv")
    rows = []
    rng = np.random.default_rng(0)
    for (level, protocol, method), vals in _group(runs).items():
        v = np.array(vals)
        boot = v[rng.integers(0, v.size, size=(2000, v.size))].mean(axis=1)
        lo, hi = np.quantile(boot, [0.025, 0.975])
        rows.append({"level": level, **LEVELS[level].as_dict(), "protocol": protocol, "method": method,
                     "test_runs": v.size, "rmse_mean": float(v.mean()), "rmse_ci_low": float(lo),
                     "rmse_ci_high": float(hi)})
    write_csv(out / "sweep.csv", rows)
    return rows


def _group(runs: list[dict]) -> dict[tuple, list[float]]:
    order = {m: i for i, m in enumerate(TABLE_ROWS)}
    groups: dict[tuple, list[float]] = {}
    for r in sorted(runs, key=lambda r: (int(r["level"]), r["protocol"], order.get(r["method"], 99))):
        groups.setdefault((int(r["level"]), r["protocol"], r["method"]), []).append(float(r["rmse"]))
    return groups


def sweep_figure(out: Path) -> Path | None:
    """``sweep.png``: each method's mean RMSE against difficulty, familiar and unfamiliar side by side."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not (out / "sweep.csv").exists():
        return None
    rows = read_csv(out / "sweep.csv")
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), squeeze=False)
    methods = [m for m in TABLE_ROWS if any(r["method"] == m for r in rows)]
    colours = dict(zip(methods, plt.cm.tab10(np.arange(len(methods)) % 10)))
    for ax, protocol in zip(axes[0], ("familiar", "unfamiliar")):
        for m in methods:
            pts = [r for r in rows if r["protocol"] == protocol and r["method"] == m]
            if not pts:
                continue
            x = np.array([int(r["level"]) for r in pts])
            y = np.array([float(r["rmse_mean"]) for r in pts])
            lo = np.array([float(r["rmse_ci_low"]) for r in pts])
            hi = np.array([float(r["rmse_ci_high"]) for r in pts])
            ls = "-" if m in METHODS else "--"
            ax.errorbar(x, y, yerr=[y - lo, hi - y], fmt="o" + ls, ms=3, capsize=2, lw=1.2,
                        color=colours[m], label=LABELS[m].split(" [")[0])
        ax.set_yscale("log")
        ax.set_xticks(range(len(LEVELS)))
        ax.set_xlabel("difficulty level (camera ×, light spread ×, mixed share, IMU ×)")
        ax.set_title(f"{protocol} terrains")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("mean RMSE of ground velocity per test run (m/s)")
    handles, names = axes[0][0].get_legend_handles_labels()  # familiar has every row (the oracle too)
    axes[0][1].legend(handles, names, fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    ticks = [f"{k}\n{c.camera_noise:g}, {c.illumination_spread:g}, {c.mixed_share:g}, {c.imu_noise:g}"
             for k, c in enumerate(LEVELS)]
    for ax in axes[0]:
        ax.set_xticklabels(ticks, fontsize=7)
    fig.suptitle("Difficulty sweep (not in the paper): dashed = reference regressors; bars: bootstrap 95 % "
                 "interval of the mean", fontsize=9)
    path = out / "sweep.png"
    atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=110, bbox_inches="tight"), binary=True)
    plt.close(fig)
    return path


if __name__ == "__main__":  # building the cache ahead of a sweep: python -m convexterrain.repro.tral_sweep
    for k in range(len(LEVELS)):
        print(k, sweep_dataset(k))
