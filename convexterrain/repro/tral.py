"""TRAL paper (Siva et al.): Tables I–II, Figs. 4–6, the λ sweep and the Sec. V claims.

``convexterrain reproduce tral [--quick] [--out DIR]`` runs the protocols of
:mod:`.tral_protocol` on the default simulated dataset (:func:`default_dataset`) and writes
into DIR (default ``paper_repro/tral/results``):

==================  ====================================================================
manifest.json       versions, seed, parameters, git revision, dataset, wall time
paper_numbers.csv   the paper's Tables I and II
runs.csv            RMSE and ER of every test run, per protocol, fold and method
fits.csv            per fit: chosen hyper-parameters, validation scores, training time;
                    TRAL rows also solver, objective, iterations, status, certificate
importance.csv      normalised modality importances of every TRAL fit
lambda_sweep.csv    λ1 = λ2 sweep on the first familiar fold
timing.json         per-frame feature extraction and TRAL prediction times (640 × 480)
table1/2.csv, .md   Tables I (familiar) and II (unfamiliar), ours beside the paper's
fig4/5/6.png        per-terrain box plots (familiar, unfamiliar); modality importance
lambda_sweep.png    mean RMSE against λ
claims.md, .json    each Sec. V claim with its verdict and evidence
paired.csv, .md     every pair of methods compared over the same test runs: mean difference,
                    bootstrap 95 % interval, Wilcoxon p, Holm-adjusted p (tral_stats.py)
sweep_runs.csv      the difficulty sweep (tral_difficulty.py): every test run at every level
sweep_fits.csv      the sweep's fits (chosen hyper-parameters, TRAL certificates)
sweep.csv, .png     mean RMSE per level, protocol and method (bootstrap 95 % interval); figure
sweep_paired.csv    the paired comparisons at each level (Holm within a level and protocol)
==================  ====================================================================

Tables I and II carry extra rows marked † (not in the paper): the reference regressors of
:mod:`.tral_reference` (global mean, oracle terrain mean, ridge, group lasso, gradient
boosting), on the same folds, scaling and validation as every other row.

``--quick`` is a smoke test of the whole pipeline, not a result: 4 runs per terrain, the
first 4 columns of every modality, 2 familiar and 2 unfamiliar folds, 3 TRAL iterations,
no λ sweep, one timed frame at 160 × 120, and a difficulty sweep of two levels on a tiny
dataset (:data:`.tral_difficulty.QUICK_DATASET`).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict
from pathlib import Path

import numpy as np
from tqdm import tqdm

from .. import features
from .._io import atomic_write
from ..data import TerrainDataset
from ..data.results import load_results
from ..estimators import TRAL
from ..metrics import per_run_scores
from ..provenance import git_revision, versions
from ..sim.run import simulate_run
from .cache import default_dataset
from .checkpoint import Checkpoint, array_digest, pins_from_args
from .terrain_dataset import _mp_context
from .tral_claims import (
    claims_markdown,
    fig6_claims,
    naming_note,
    ordering_claims,
    stability_claim,
    timing_claims,
)
from .tral_outputs import LABELS, TABLE_ROWS, draw_all, paper_rows, read_csv, write_csv, write_tables
from .tral_paper import METHODS, TABLE_NAMES
from .tral_protocol import (
    GRIDS,
    GROUND_VELOCITY,
    INNER_FOLDS,
    FeaturePrep,
    FoldResult,
    TRALConfig,
    familiar_splits,
    iter_splits,
    run_fold,
)
from .tral_reference import reference_rows
from .tral_stats import write_paired
from .tral_sweep import difficulty_manifest, run_sweep, summarise_sweep, sweep_figure, sweep_paired

SWEEP_LAMBDAS = (0.05, 0.5, 5.0, 500.0)
QUICK = {"runs_per_terrain": 4, "columns_per_modality": 4, "n_folds": 2, "unfamiliar_folds": 2, "max_iter": 3}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seed", type=int, default=0, help="seed of the fold assignment (default 0)")
    parser.add_argument("--folds", type=int, default=3, help="familiar-terrain folds (default 3)")
    parser.add_argument("--solver", default="mm", help="TRAL solver (default mm)")
    parser.add_argument("--max-iter", type=int, default=None, help="TRAL iteration budget per fit (default 300)")
    parser.add_argument("--no-sweep", action="store_true", help="skip the λ sweep")
    parser.add_argument("--no-difficulty", action="store_true", help="skip the difficulty sweep (tral_difficulty.py)")
    parser.add_argument("--difficulty-only", action="store_true",
                        help="run only the difficulty sweep (merge it into a full run with --from-results --merge)")
    parser.add_argument("--from-results", action="store_true",
                        help="only redraw tables, figures and claims from the files already in --out")
    parser.add_argument("--only", default=None,
                        help="run only these folds, e.g. 'unfamiliar:2,unfamiliar:3' (no sweep); see --merge")
    parser.add_argument("--merge", nargs="*", default=(),
                        help="with --from-results: first append the folds saved in these results directories")
    parser.add_argument("--jobs", type=int, default=1, help="folds fitted in parallel processes (default 1)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def quick_dataset(ds: TerrainDataset, runs_per_terrain: int, columns_per_modality: int) -> TerrainDataset:
    """The first runs of every terrain and the first columns of every modality (``--quick``)."""
    keep_runs = np.concatenate([np.unique(ds.run_ids[ds.terrain == t])[:runs_per_terrain]
                                for t in range(len(ds.terrain_names))])
    rows = np.isin(ds.run_ids, keep_runs)
    starts = np.concatenate([[0], np.cumsum(ds.modality_sizes)[:-1]])
    cols = np.concatenate([s + np.arange(min(k, columns_per_modality)) for s, k in zip(starts, ds.modality_sizes)])
    return TerrainDataset(X=ds.X[np.ix_(rows, cols)], Y=ds.Y[rows], terrain=ds.terrain[rows],
                          terrain_names=ds.terrain_names,
                          modalities=tuple((n, min(k, columns_per_modality)) for n, k in ds.modalities),
                          run_ids=ds.run_ids[rows], control_names=ds.control_names,
                          meta={"quick_subset_of": {k: ds.meta.get(k) for k in ("sim_version", "seed")}})



def lambda_sweep(ds: TerrainDataset, cfg: TRALConfig, seed: int, n_folds: int) -> list[dict]:
    """TRAL with λ1 = λ2 = λ over :data:`SWEEP_LAMBDAS` on the first familiar fold (Sec. V-B claim)."""
    split = familiar_splits(ds, n_folds, seed)[0]
    prep = FeaturePrep(ds.X[split.train], ds.modality_sizes)
    Xtr, Xte = prep.transform(ds.X[split.train]), prep.transform(ds.X[split.test])
    rows = []
    for lam in SWEEP_LAMBDAS:
        est = TRAL(lam1=lam, lam2=lam, solver=cfg.solver, max_iter=cfg.max_iter, time_limit=cfg.time_limit,
                   tol=cfg.tol).fit(Xtr, ds.Y[split.train], ds.terrain[split.train], prep.sizes)
        pred = est.predict(Xte)
        scores = per_run_scores(ds.Y[split.test, GROUND_VELOCITY], pred[:, GROUND_VELOCITY], ds.run_ids[split.test])
        rmse = np.array([s[0] for s in scores.values()])
        er = np.array([s[1] for s in scores.values()])
        rows.append({"lam": lam, "rmse_mean": rmse.mean(), "rmse_std": rmse.std(ddof=1),
                     "er_percent_mean": 100 * er.mean(), "objective": est.objective_, "n_iter": est.n_iter_,
                     "status": est.result_.status})
    return rows


def frame_timing(ds: TerrainDataset, n_frames: int, width: int, height: int, seed: int) -> dict:
    """Median per-frame time of feature extraction and of TRAL's Eq. (6) on one frame.

    Frames come from one simulated grass run at the given resolution; rendering is not timed.
    OpenCV runs on one thread; numpy's BLAS threads are fixed when numpy is imported, so
    the prediction (a d × r product) is timed as configured by the environment (recorded).
    """
    import cv2

    threads_before = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        run = simulate_run("grass", np.random.SeedSequence(seed), duration=4.0, width=width, height=height)
        frames = np.flatnonzero(run.frame_times >= 1.0)[:n_frames]
        ext = []
        for i in frames:
            fr = run.render(int(i))
            t_imu, imu = run.window("imu", int(i), 1.0)
            t_od, od = run.window("odometry", int(i), 1.0)
            t0 = time.perf_counter()
            blocks = features.extract_frame_features(fr.rgb, fr.depth, fr.points, imu=(t_imu, imu[:, :3], imu[:, 3:]),
                                                     odom=(t_od, od[:, :2].mean(axis=1), od[:, 2]))
            ext.append(time.perf_counter() - t0)
        x = np.concatenate([b for _, b in blocks])[None, :]
    finally:
        cv2.setNumThreads(threads_before)
    d = x.shape[1]
    rng = np.random.default_rng(seed)
    W = rng.standard_normal((d, ds.Y.shape[1]))  # timing only: Eq. (6) costs the same for any W = VU
    pred = []
    for _ in range(1000):
        t0 = time.perf_counter()
        _ = x @ W
        pred.append(time.perf_counter() - t0)
    return {"feature_extraction_s_median": float(np.median(ext)), "tral_prediction_s_median": float(np.median(pred)),
            "n_frames": len(ext), "n_predictions": len(pred), "width": width, "height": height, "d": d,
            "threads": "OpenCV 1 thread, BLAS threads " + str(os.environ.get("OPENBLAS_NUM_THREADS", "default"))}


def _run_task(task: tuple[str, tuple]) -> object:
    kind, task_args = task
    return run_fold(*task_args) if kind == "fold" else lambda_sweep(*task_args)


def _task_key(task: tuple[str, tuple]) -> str:
    kind, task_args = task
    return "sweep" if kind == "sweep" else f"fold-{task_args[1].protocol}-{task_args[1].fold}"


def _unit_value(task: tuple[str, tuple], value: object) -> object:
    # A checkpointed fold is a FoldResult's fields; the sweep is its list of rows.
    return FoldResult(**value) if task[0] == "fold" else value


def _write_partial(out: Path, tasks: list, done: dict[int, object]) -> None:
    """The CSV files of every completed task, in task order."""
    result = FoldResult()
    for i in sorted(done):
        if tasks[i][0] == "fold":
            result.runs += done[i].runs
            result.fits += done[i].fits
            result.importance += done[i].importance
        else:
            write_csv(out / "lambda_sweep.csv", done[i])
    write_csv(out / "runs.csv", result.runs)
    write_csv(out / "fits.csv", result.fits)
    write_csv(out / "importance.csv", result.importance)


def _setup(args: argparse.Namespace) -> tuple[TerrainDataset, TRALConfig, int, int | None]:
    """Dataset, TRAL configuration and fold counts of a run (``--quick`` or full)."""
    quick = bool(args.quick)
    ds = default_dataset(progress=not args.quiet)
    if quick:
        ds = quick_dataset(ds, QUICK["runs_per_terrain"], QUICK["columns_per_modality"])
    n_folds = QUICK["n_folds"] if quick else int(args.folds)
    unfamiliar_folds = QUICK["unfamiliar_folds"] if quick else None
    max_iter = args.max_iter if args.max_iter is not None else (QUICK["max_iter"] if quick else TRALConfig.max_iter)
    return ds, TRALConfig(solver=args.solver, max_iter=max_iter), n_folds, unfamiliar_folds


def write_timing(out: Path, ds: TerrainDataset, quick: bool, seed: int) -> None:
    timing = frame_timing(ds, 1 if quick else 5, 160 if quick else 640, 120 if quick else 480, seed)
    atomic_write(out / "timing.json", lambda fh: json.dump(timing, fh, indent=1), binary=False)


def write_manifest(out: Path, args: argparse.Namespace, ds: TerrainDataset, cfg: TRALConfig, n_folds: int,
                   unfamiliar_folds: int | None, wall_time: float | None) -> None:
    """The manifest; ``wall_time`` is None when it is written by ``--from-results`` (see ``note``)."""
    quick = bool(args.quick)
    completed = sorted({(f["protocol"], int(f["fold"])) for f in read_csv(out / "fits.csv")}) \
        if (out / "fits.csv").exists() else []
    manifest = {
        "reproduction": "tral", "quick": quick, "seed": args.seed, "familiar_folds": n_folds,
        "unfamiliar_folds": unfamiliar_folds or len(ds.terrain_names), "tral": asdict(cfg),
        "grids": GRIDS, "inner_folds": INNER_FOLDS, "sweep_lambdas": list(SWEEP_LAMBDAS) if not quick else [],
        "difficulty_sweep": difficulty_manifest(quick) if (out / "sweep_runs.csv").exists() else None,
        "quick_settings": QUICK if quick else None, "dataset": repr(ds),
        "dataset_meta": {k: ds.meta.get(k) for k in ("sim_version", "seed", "n_instances", "width", "height")},
        "git_revision": git_revision(), "versions": versions(), "wall_time_s": wall_time,
        "completed_folds": [f"{p} {k}" for p, k in completed],
        "complete": len(completed) == n_folds + (unfamiliar_folds or len(ds.terrain_names)),
        "note": None if wall_time is not None else
        "manifest written by --from-results: the folds were run by separate or interrupted processes",
    }
    atomic_write(out / "manifest.json", lambda fh: json.dump(manifest, fh, indent=1, default=str), binary=False)


def record_sweep(out: Path, quick: bool) -> None:
    """Add the difficulty sweep's settings to a manifest written before its files were merged in."""
    path = out / "manifest.json"
    if not (path.exists() and (out / "sweep_runs.csv").exists()):
        return
    manifest = json.loads(path.read_text())
    if manifest.get("difficulty_sweep") is None:
        manifest["difficulty_sweep"] = {**difficulty_manifest(quick),
                                        "note": "sweep run by a separate process; files merged by --from-results"}
        atomic_write(path, lambda fh: json.dump(manifest, fh, indent=1, default=str), binary=False)


def merge_results(out: Path, other: Path) -> None:
    """Append the per-fold files of another results directory (folds run as separate processes)."""
    for name in ("sweep_runs.csv", "sweep_fits.csv"):  # a sweep run on its own: its files as they are
        if (other / name).exists() and not (out / name).exists():
            write_csv(out / name, read_csv(other / name))
    for name in ("runs.csv", "fits.csv", "importance.csv"):
        if not (other / name).exists():
            continue
        mine = read_csv(out / name) if (out / name).exists() else []
        seen = {(r["protocol"], r["fold"]) for r in mine}
        mine += [r for r in read_csv(other / name) if (r["protocol"], r["fold"]) not in seen]
        order = {"familiar": 0, "unfamiliar": 1}
        write_csv(out / name, sorted(mine, key=lambda r: (order[r["protocol"]], int(r["fold"]))))


def finish(out: Path) -> list[dict]:
    """Tables, figures and claims from the saved files (also what ``--from-results`` runs)."""
    tables = write_tables(out)
    draw_all(out)
    timing = load_results(out / "timing.json") if (out / "timing.json").exists() else {}
    claims = ordering_claims(tables)
    stab = stability_claim(out)
    claims += ([stab] if stab else []) + fig6_claims(out) + timing_claims(timing) + [naming_note()]
    titles = {p: f"{TABLE_NAMES[p]}: {p} terrains" for p in TABLE_NAMES}
    write_paired(out, list(TABLE_ROWS), LABELS, titles)
    if (out / "sweep_runs.csv").exists():
        summarise_sweep(out)
        sweep_paired(out)
        sweep_figure(out)
    atomic_write(out / "claims.json", lambda fh: json.dump(claims, fh, indent=1, ensure_ascii=False), binary=False)
    atomic_write(out / "claims.md", lambda fh: fh.write(claims_markdown(claims)), binary=False)
    return claims


def run(args: argparse.Namespace) -> int:
    out = Path(args.out or "paper_repro/tral/results")
    out.mkdir(parents=True, exist_ok=True)
    if args.from_results:
        for other in args.merge:
            merge_results(out, Path(other))
        # An interrupted run leaves its completed folds but no timing or manifest: add them.
        if not (out / "timing.json").exists() or not (out / "manifest.json").exists():
            ds, cfg, n_folds, unfamiliar_folds = _setup(args)
            if not (out / "timing.json").exists():
                write_timing(out, ds, bool(args.quick), args.seed)
            if not (out / "manifest.json").exists():
                write_manifest(out, args, ds, cfg, n_folds, unfamiliar_folds, None)
        record_sweep(out, bool(args.quick))
        for c in finish(out):
            print(f"[{c['verdict'] or '-'}] {c['claim']}")
        return 0
    started = time.perf_counter()
    ds, cfg, n_folds, unfamiliar_folds = _setup(args)
    if args.difficulty_only:
        ckpt = Checkpoint(out, "tral", pins_from_args(args), fresh=getattr(args, "fresh", False))
        run_sweep(out, bool(args.quick), cfg, n_folds, args.seed, args.jobs, args.quiet, ckpt)
        summarise_sweep(out)
        sweep_paired(out)
        sweep_figure(out)
        ckpt.clear()
        print(f"difficulty sweep in {out} ({time.perf_counter() - started:.0f} s)")
        return 0
    quick = bool(args.quick)
    splits = list(iter_splits(ds, n_folds, args.seed, unfamiliar_folds))
    if args.only:
        wanted = {tuple(item.split(":")) for item in args.only.split(",")}
        splits = [sp for sp in splits if (sp.protocol, str(sp.fold)) in wanted]
    write_csv(out / "paper_numbers.csv", paper_rows())
    sweep = not (quick or args.no_sweep or args.only)
    if not sweep:
        (out / "lambda_sweep.csv").unlink(missing_ok=True)
    # Folds and the sweep are independent tasks. The CSV files are rewritten after each
    # completed fold (in split order), so an interrupted run leaves usable partial results.
    tasks = [("sweep", (ds, cfg, args.seed, n_folds))] if sweep else []
    tasks += [("fold", (ds, split, METHODS + reference_rows(split.protocol), cfg, args.seed)) for split in splits]
    # Each finished task is also saved as a checkpoint unit: a rerun of an interrupted run
    # with the same arguments loads those and computes only the rest (repro/checkpoint.py).
    ckpt = Checkpoint(out, "tral", pins_from_args(args, dataset_sha256=array_digest(
        ds.X, ds.Y, ds.terrain, ds.run_ids, np.array(ds.modality_sizes))), fresh=getattr(args, "fresh", False))
    keys = [_task_key(t) for t in tasks]
    done: dict[int, object] = {i: _unit_value(t, ckpt.load(k)[0]) for i, (t, k) in enumerate(zip(tasks, keys))
                               if k in ckpt}
    if done:  # the files of the units finished before an interruption, whatever happens next
        _write_partial(out, tasks, done)

    def finished(i: int, value: object) -> None:
        saved = ckpt.save(keys[i], asdict(value) if isinstance(value, FoldResult) else value)[0]
        done[i] = _unit_value(tasks[i], saved)  # as a resumed run will load it
        _write_partial(out, tasks, done)
        bar.update()

    todo = [i for i in range(len(tasks)) if i not in done]
    with tqdm(total=len(tasks), initial=len(done), desc="TRAL reproduction", unit="task", disable=args.quiet) as bar:
        if args.jobs > 1 and len(todo) > 1:
            with ProcessPoolExecutor(max_workers=args.jobs, mp_context=_mp_context()) as pool:
                futures = {pool.submit(_run_task, tasks[i]): i for i in todo}
                for fut in as_completed(futures):
                    finished(futures[fut], fut.result())
        else:
            for i in todo:
                finished(i, _run_task(tasks[i]))
    if not (args.no_difficulty or args.only):
        run_sweep(out, quick, cfg, n_folds, args.seed, args.jobs, args.quiet, ckpt)
    else:
        for name in ("sweep_runs.csv", "sweep_fits.csv", "sweep.csv", "sweep_paired.csv", "sweep.png"):
            (out / name).unlink(missing_ok=True)
    write_timing(out, ds, quick, args.seed)
    write_manifest(out, args, ds, cfg, n_folds, unfamiliar_folds, time.perf_counter() - started)
    claims = finish(out)
    ckpt.clear()  # every output is written: the results directory holds results only
    if not args.quiet:
        for name in ("table1.md", "table2.md", "paired.md"):  # a run with --only may have one protocol only
            if (out / name).exists():
                print((out / name).read_text())
        for c in claims:
            print(f"[{c['verdict'] or '-'}] {c['claim']}")
        print(f"results in {out}")
    return 0
