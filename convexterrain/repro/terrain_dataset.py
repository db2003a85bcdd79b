"""The simulated TRAL dataset: runs over the five terrains, subsampled frames, feature rows.

TRAL paper Sec. V-A: twenty 10–25 s runs per terrain type, 4000 instances in total. Here

* run ``j`` of terrain ``name`` has the seed ``SeedSequence(seed, spawn_key=(crc32(name), j))``:
  a run is the same whatever other terrains or runs are built, and in whatever order;
* the ``n_instances`` are split evenly over the terrains, and within a terrain over its
  runs in proportion to their usable frames (largest remainders). A frame is usable once
  ``WINDOW`` seconds of proprioception precede it; the kept frames of a run are evenly
  spaced over its usable frames. Only kept frames are rendered;
* every kept frame gives one row: the ten modalities of
  :func:`convexterrain.features.extract_frame_features` from the colour image, depth
  image, point cloud, and the native-rate IMU (100 Hz) and odometry (50 Hz) samples of the
  last ``WINDOW`` seconds (the feature extractor resamples them itself: IMU to 100 Hz so the
  vibration bands up to 40 Hz survive, odometry to the paper's 30 Hz). Wheel speed is the
  mean of the two encoders, body speed the visual-odometry estimate; the commanded speed is
  *not* passed (it is the demonstration, Y). The row's Y is the expert's control at the frame
  time (the 50 Hz command stream linearly interpolated on the 30 Hz camera clock).

It lives in :mod:`convexterrain.repro`, above both :mod:`convexterrain.sim` (the physics,
which knows nothing of features) and :mod:`convexterrain.features` (which knows nothing of
simulators): this is where the two meet.
"""

from __future__ import annotations

import os
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict
from multiprocessing import get_context

import numpy as np
from tqdm import tqdm

from .. import __version__, features
from ..data import TerrainDataset
from ..errors import DataError
from ..features.frames import WINDOW_S, frame_features
from ..sim.conditions import MIXED_PARTNER_FRACTION, MIXED_PATCH_WAVELENGTH, SensingConditions
from ..sim.run import (
    as_seed_sequence,
    check_resolution,
    child_rng,
    frame_times,
    run_duration,
    run_seed,
    simulate_run,
)
from ..sim.terrain import TERRAINS, MixedTerrain, TerrainParams, resolve_terrain

SIM_VERSION = "1"  # bump when the physics, expert or sampling change the data
WINDOW = WINDOW_S  # s of proprioception before each frame that feed its features
CONTROL_NAMES = ("linear_velocity", "angular_velocity")
_MIXING = 7  # seed component of a run's mixing draw, after the seven of sim/run.py


def usable_frames(duration: float) -> np.ndarray:
    """Indices of the frames of a run that have ``WINDOW`` seconds of streams before them."""
    return np.flatnonzero(frame_times(duration) >= WINDOW)


def allocate(total: int, capacity: np.ndarray) -> np.ndarray:
    """Split ``total`` over bins in proportion to ``capacity`` (largest remainders, capped)."""
    capacity = np.asarray(capacity, dtype=np.int64)
    if total > capacity.sum():
        raise DataError(f"cannot take {total} frames from {capacity.sum()} usable ones")
    share = total * capacity / capacity.sum()
    out = np.minimum(np.floor(share).astype(np.int64), capacity)
    order = np.argsort(-(share - np.floor(share)), kind="stable")
    i = 0
    while out.sum() < total:
        k = order[i % order.size]
        if out[k] < capacity[k]:
            out[k] += 1
        i += 1
    return out


def _check_int(value: object, name: str, lo: int) -> int:
    if not isinstance(value, int | np.integer) or isinstance(value, bool):
        raise DataError(f"{name} must be an integer, got {value!r}")
    if value < lo:
        raise DataError(f"{name} must be at least {lo}, got {value}")
    return int(value)


def _features_for_run(task: tuple) -> tuple[np.ndarray, np.ndarray, dict]:
    """Worker: simulate one run, render its kept frames, extract one feature row per frame."""
    terrain, ss, width, height, keep, *rest = task  # a sixth element: SensingConditions
    run = simulate_run(terrain, ss, width=width, height=height, keep_frames=None,
                       conditions=rest[0] if rest else None)
    t_imu, imu = run.streams["imu"]
    t_od, od = run.streams["odometry"]
    imu_stream, odom_stream = (t_imu, imu[:, :3], imu[:, 3:]), (t_od, od[:, :2].mean(axis=1), od[:, 2])
    rows = []
    for i in keep:
        fr = run.render(int(i))
        blocks = frame_features(float(run.frame_times[i]), fr.rgb, fr.depth, fr.points, imu_stream, odom_stream,
                                WINDOW)
        rows.append(np.concatenate([b for _, b in blocks]))
        sizes = tuple((n, int(b.size)) for n, b in blocks)
    X = np.vstack(rows)
    Y = run.controls[keep]
    sel = run.frame_times >= WINDOW
    t_imu, imu = run.streams["imu"]
    summary = {
        "terrain": run.terrain, "duration": round(run.duration, 6), "frames": int(len(keep)),
        "mean_linear_velocity": float(run.controls[sel, 0].mean()),
        "std_angular_velocity": float(run.controls[sel, 1].std()),
        "mean_slip": float(run.truth["slip"][sel].mean()),
        "accel_z_variance": float(imu[t_imu >= WINDOW, 2].var()),
        "mean_power": float(run.resampled["power"][sel, 0].mean()),
        "modalities": sizes,
    }
    return X, Y, summary


def _mp_context():
    # fork where available: no `if __name__ == "__main__"` guard needed in user scripts, and
    # workers start without re-importing numpy / OpenCV. Results never depend on the context.
    import multiprocessing

    return get_context("fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn")


def _init_worker() -> None:
    import cv2

    cv2.setNumThreads(1)  # one process per core already


def mixed_partner(p: TerrainParams, ss: np.random.SeedSequence, params: list, share: float) -> TerrainParams | None:
    """The partner terrain of a run under ``SensingConditions.mixed_share``, or None (a pure run).

    One draw from the run's own seed decides whether the run is mixed, a second which of the
    other terrains of the same setting (indoor / outdoor) it is mixed with; no draw is made
    when ``share == 0``, so the default plan is unchanged.
    """
    if share == 0 or not isinstance(p, TerrainParams):
        return None
    partners = [q for q in params if isinstance(q, TerrainParams) and q.name != p.name and q.indoor == p.indoor]
    rng = child_rng(ss, _MIXING)
    mixed = rng.random() < share
    if not mixed or not partners:
        return None
    return partners[int(rng.integers(len(partners)))]


def plan_runs(runs_per_terrain: int = 20, seed: int = 0, width: int = 640, height: int = 480,
              n_instances: int = 4000, terrains: object = None,
              conditions: SensingConditions | None = None) -> tuple[list, list, list, list]:
    """Which runs :func:`simulate_dataset` simulates and which of their frames it keeps (module docstring).

    Returns
    -------
    params : the terrain parameters, in label order.
    tasks : one ``(params, seed_sequence, width, height, keep)`` per run with kept frames; with
        ``conditions`` the terrain of a mixed run is a :class:`MixedTerrain` (labelled with its
        dominant terrain) and ``conditions`` is appended as a sixth element.
    labels, run_ids : per task, the terrain label and run id of each kept frame.
    """
    runs_per_terrain = _check_int(runs_per_terrain, "runs_per_terrain", 1)
    seed = _check_int(seed, "seed", 0)
    width, height = check_resolution(width, height)
    if terrains is None:
        terrains = list(TERRAINS)
    if isinstance(terrains, str | TerrainParams | MixedTerrain) or not hasattr(terrains, "__iter__"):
        raise DataError("terrains must be a sequence of terrain names or parameter sets")
    params = [resolve_terrain(t) for t in terrains]
    if not params:
        raise DataError("terrains is empty")
    names = [p.name for p in params]
    if len(set(names)) != len(names):
        raise DataError(f"terrains has duplicate names: {names}")
    n_instances = _check_int(n_instances, "n_instances", len(params))

    seeds = [[run_seed(seed, p.name, j) for j in range(runs_per_terrain)] for p in params]
    usable = [[usable_frames(run_duration(s)) for s in row] for row in seeds]
    base, extra = divmod(n_instances, len(params))
    quota = [base + (i < extra) for i in range(len(params))]
    tasks, labels, run_ids = [], [], []
    for i, p in enumerate(params):
        cap = np.array([u.size for u in usable[i]])
        if quota[i] > cap.sum():
            raise DataError(f"n_instances = {n_instances} asks {quota[i]} frames of terrain '{p.name}', but its "
                            f"{runs_per_terrain} run(s) have only {cap.sum()} usable frames; use more runs or "
                            "fewer instances")
        per_run = allocate(quota[i], cap)
        for j, k in enumerate(per_run):
            u = usable[i][j]
            if k == 0:
                continue
            keep = u[np.round(np.linspace(0, u.size - 1, int(k))).astype(np.int64)]
            if conditions is None:
                tasks.append((p, seeds[i][j], width, height, keep))
            else:
                partner = mixed_partner(p, seeds[i][j], params, conditions.mixed_share)
                ground = p if partner is None else MixedTerrain(p, partner, MIXED_PARTNER_FRACTION,
                                                                MIXED_PATCH_WAVELENGTH)
                tasks.append((ground, seeds[i][j], width, height, keep, conditions))
            labels.append(np.full(int(k), i))
            run_ids.append(np.full(int(k), i * runs_per_terrain + j))

    return params, tasks, labels, run_ids


def simulate_dataset(runs_per_terrain: int = 20, seed: int = 0, width: int = 640, height: int = 480,
                     n_instances: int = 4000, terrains: object = None, progress: bool = True,
                     n_jobs: int = 1, conditions: SensingConditions | None = None) -> TerrainDataset:
    """Build the simulated TRAL dataset (TRAL paper Sec. V-A / V-B).

    Parameters
    ----------
    runs_per_terrain : int
        Runs per terrain type (paper: 20).
    seed : int
        Root seed; the same arguments give the same bytes.
    width, height : int
        Camera resolution (at least 64 pixels each).
    n_instances : int
        Rows of the dataset (paper: 4000), split evenly over the terrains.
    terrains : sequence of str / TerrainParams / MixedTerrain, optional
        Default: the five types in the order concrete, grass, mud, pebble, rock.
    progress : bool
        A tqdm bar over runs on stderr.
    n_jobs : int
        Worker processes; the result does not depend on it.
    conditions : SensingConditions, optional
        Camera and IMU noise, spread of the light, share of mixed-terrain runs
        (:mod:`convexterrain.sim.conditions`). None (the default) and ``SensingConditions()``
        give the same bytes; other values are recorded in ``meta["conditions"]`` and the
        mixed runs in ``meta["mixed_runs"]`` (run id -> partner terrain).

    Returns
    -------
    TerrainDataset
        X with the ten modalities of ``convexterrain.features.MODALITIES``, Y with columns
        ``linear_velocity`` (m/s) and ``angular_velocity`` (rad/s), terrain labels, run ids,
        and ``meta`` with the seed, the parameters, per-run summaries and versions.

    Raises
    ------
    DataError
        Bad arguments, e.g. unknown terrain, ``runs_per_terrain < 1``, resolution below 64,
        or more instances than usable frames.
    """
    n_jobs = _check_int(n_jobs, "n_jobs", 1)
    if conditions is not None and not isinstance(conditions, SensingConditions):
        raise DataError(f"conditions must be SensingConditions, got {type(conditions).__name__}")
    if conditions is not None and conditions.is_default:
        conditions = None  # the default simulator, bit for bit
    params, tasks, labels, run_ids = plan_runs(runs_per_terrain, seed, width, height, n_instances, terrains,
                                               conditions)
    names = [p.name for p in params]
    runs_per_terrain, seed, n_instances = int(runs_per_terrain), int(seed), int(n_instances)
    width, height = int(width), int(height)

    bar = tqdm(total=len(tasks), desc="simulating runs", unit="run", file=sys.stderr, disable=not progress)
    results = []
    try:
        if n_jobs == 1 or len(tasks) == 1:
            for task in tasks:
                results.append(_features_for_run(task))
                bar.update(1)
        else:
            with ProcessPoolExecutor(max_workers=min(n_jobs, len(tasks)), mp_context=_mp_context(),
                                     initializer=_init_worker) as pool:
                for res in pool.map(_features_for_run, tasks):
                    results.append(res)
                    bar.update(1)
    finally:
        bar.close()

    X = np.vstack([r[0] for r in results])
    Y = np.vstack([r[1] for r in results])
    modalities = results[0][2]["modalities"]
    if tuple(m for m, _ in modalities) != tuple(features.MODALITIES):
        raise DataError(f"feature blocks {[m for m, _ in modalities]} are not in MODALITIES order")
    summaries = [{k: v for k, v in r[2].items() if k != "modalities"} for r in results]
    meta = {
        "generator": "convexterrain.repro.simulate_dataset",
        "sim_version": SIM_VERSION,
        "package_version": __version__,
        "numpy_version": np.__version__,
        "seed": seed,
        "runs_per_terrain": runs_per_terrain,
        "width": width,
        "height": height,
        "n_instances": n_instances,
        "window_s": WINDOW,
        "terrains": [p.as_dict() for p in params],
        "feature_config": {k: (list(v) if isinstance(v, tuple) else v)
                           for k, v in asdict(features.FeatureConfig()).items()},
        "runs": summaries,
    }
    if conditions is not None:
        meta["conditions"] = conditions.as_dict()
        meta["mixed_runs"] = {str(int(r[0])): t[0].b.name for t, r in zip(tasks, run_ids)
                              if isinstance(t[0], MixedTerrain)}
    return TerrainDataset(X=X, Y=Y, terrain=np.concatenate(labels).astype(np.int64), terrain_names=tuple(names),
                          modalities=modalities, run_ids=np.concatenate(run_ids).astype(np.int64),
                          control_names=CONTROL_NAMES, meta=meta)


def default_jobs() -> int:
    """Worker processes for the default build: the available cores, at most 2."""
    return max(1, min(2, os.cpu_count() or 1))


__all__ = ["simulate_dataset", "SIM_VERSION", "WINDOW", "CONTROL_NAMES", "run_seed", "as_seed_sequence"]
