"""PU lidar traversability: Fig. 6 (Robot1, forest and campus), Table I (Robot2, campus), Figs. 4–5 maps.

Protocol (PU paper Sec. V): each robot is driven by the operator over a training route on
the campus; its local maps (d_M = 20 m, a feature vector per cell every d_P = 0.5 m, lidar
range 20 m) train the PNB and POS classifiers sequentially, with terrain models. The
classifiers, frozen, classify every cell of every local map of the evaluation tracks
(Robot1: the forest track and a campus track; Robot2: a campus track); a cell is traversable
iff P(trav | f_1..f_n) > 0.5. Precision, recall and specificity use the 8-neighbour
false-positive rule, summed over the local maps of a track. Feature sets: Full, NoRe, NoRS.

Outputs in ``--out``: ``results.json`` (every measure and count, the manifest), ``measures.csv``,
``maps.npz`` (the traversability maps of Figs. 4–5), and from those files ``fig6.png``,
``table1.md``, ``fig4_forest_robot1.png``, ``fig5_campus_robot2.png``.
"""

from __future__ import annotations

import argparse
import csv
import io
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from .._io import atomic_write
from ..baselines import pu
from ..data.results import load_npz, load_results
from ..errors import DataError
from ..features.lidar_cells import ABLATIONS, LocalMap, Vocabulary
from ..metrics import precision_recall_specificity, traversability_counts
from ..provenance import git_revision, versions
from ..sim.lidar import Lidar
from ..sim.lidar_robot import ROBOTS
from ..sim.lidar_track import record_track
from ..sim.lidar_worlds import campus_scene, forest_scene
from ..verification.reports import write_json_atomic, write_text_atomic
from .checkpoint import Checkpoint, pins_from_args
from .pu_data import TrackMaps, stack_maps, track_maps
from .streams import stream

#: robot -> (training route on the campus, [(evaluation track name, scene, route), ...]).
EXPERIMENTS = {
    "robot1": ("robot1_train", [("forest", "forest", "robot1_forest"), ("campus", "campus", "robot1_campus")]),
    "robot2": ("robot2_train", [("campus", "campus", "robot2_campus")]),
}
CLASSIFIERS = {"PNB": pu.PositiveNaiveBayes, "POS": pu.ElkanNoto}
FIGURE_TRACKS = ("robot1_forest", "robot2_campus")  # the middle local map of each is drawn (Figs. 4–5)
PAPER_NUMBERS = Path(__file__).resolve().parents[2] / "paper_repro" / "pu" / "paper_numbers.json"

PARAMS = {"cell": 0.5, "d_P": 0.5, "d_M": 20.0, "max_range": 20.0, "min_points": 5, "prior": 0.5, "alpha": 0.05,
          "n_beams": 32, "n_azimuth": 1024, "max_length": None}
QUICK = {"n_azimuth": 256, "max_length": 20.0}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--seed", type=int, default=0, help="seed of the scenes and the lidar noise")
    p.add_argument("--quiet", action="store_true", help="no progress bars")


def _classify(model, lmap: LocalMap) -> np.ndarray:
    return model.predict_proba(lmap.words) > 0.5


def _grid(ij: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    # The local map's cells on their bounding grid: (values grid, observed mask, origin).
    lo = ij.min(axis=0)
    shape = tuple(ij.max(axis=0) - lo + 1)
    g = np.zeros(shape, dtype=values.dtype)
    obs = np.zeros(shape, dtype=bool)
    g[ij[:, 0] - lo[0], ij[:, 1] - lo[1]] = values
    obs[ij[:, 0] - lo[0], ij[:, 1] - lo[1]] = True
    return g, obs, lo


def evaluate(model, ablation: str, test: TrackMaps) -> dict[str, int]:
    """Counts summed over the local maps of ``test`` (each map's own grid for the 8-neighbour rule)."""
    tot = {"tp": 0, "fp": 0, "tn": 0, "fn": 0, "ignored": 0}
    for lmap, truth in zip(test.maps[ablation], test.truth):
        pred, obs, _ = _grid(lmap.ij, _classify(model, lmap))
        t, _, _ = _grid(lmap.ij, truth)
        for k, v in traversability_counts(pred, t, obs).items():
            tot[k] += v
    return tot



def _top_view(scene, ij: np.ndarray, cell: float) -> np.ndarray:
    # The scene under a local map's cells, quantised to bytes: reflectance, vegetation height (cm), objects.
    lo, hi = ij.min(axis=0), ij.max(axis=0) + 1
    c = int(round(cell / scene.res))
    sl = (slice(lo[0] * c, hi[0] * c), slice(lo[1] * c, hi[1] * c))
    return np.stack([np.round(255 * scene.ground_refl[sl]), np.clip(np.round(100 * scene.veg[sl]), 0, 255),
                     255 * (scene.solid[sl] > 0)], -1).astype(np.uint8)


def _c_diagnostics(model: pu.ElkanNoto) -> dict:
    # The maximum estimate of c per terrain model and the counts C(f*, PD), C(f*, UD) of the
    # word f* that attains it (what sets POS's scale).
    counts = []
    for k, m in enumerate(model.models_):
        f = int(np.argmax(np.where(m.positive + m.unlabelled > 0, model.label_proba(k), -1.0)))
        counts.append([int(m.positive[f]), int(m.unlabelled[f])])
    return {"c": model.c_, "c_word_counts": counts}


def track_arrays(tm: TrackMaps) -> dict[str, np.ndarray]:
    """The arrays of a track's local maps, flat (a checkpoint unit's members)."""
    out = {f"truth__{k}": t for k, t in enumerate(tm.truth)}
    for a, maps in tm.maps.items():
        for k, m in enumerate(maps):
            out.update({f"{a}__{k}__ij": m.ij, f"{a}__{k}__words": m.words, f"{a}__{k}__labelled": m.labelled})
    return out


def track_from_arrays(name: str, arrays: dict[str, np.ndarray]) -> TrackMaps:
    """The inverse of :func:`track_arrays`."""
    n = sum(key.startswith("truth__") for key in arrays)
    maps = {a: [LocalMap(arrays[f"{a}__{k}__ij"], arrays[f"{a}__{k}__words"], arrays[f"{a}__{k}__labelled"])
                for k in range(n)] for a in ABLATIONS}
    return TrackMaps(name, maps, [arrays[f"truth__{k}"] for k in range(n)])


#: Kinds of random stream: keys (kind, k) of :func:`~convexterrain.repro.streams.stream`.
SCENE, TRACK = 1, 2


def run_experiments(params: dict, seed: int, progress: bool = True, ckpt: Checkpoint | None = None
                    ) -> tuple[dict, dict]:
    """Simulate, train and evaluate; returns (results, maps for the figures).

    With ``ckpt``, each recorded track is a checkpoint unit (loaded if already finished).
    """
    t0 = time.perf_counter()
    lidar = Lidar(n_beams=params["n_beams"], n_azimuth=params["n_azimuth"], max_range=params["max_range"])
    scenes = {"campus": campus_scene(stream(seed, SCENE, 1)), "forest": forest_scene(stream(seed, SCENE, 2))}
    vocab = Vocabulary()
    results: dict = {"experiments": {}}
    figure_maps: dict[str, np.ndarray] = {}
    jobs = [(r, scene, route) for r, (train, tests) in EXPERIMENTS.items()
            for scene, route in [("campus", train)] + [(t[1], t[2]) for t in tests]]
    tracks: dict[tuple[str, str], TrackMaps] = {}
    stats: dict[str, dict] = {}
    for k, (robot, scene_name, route) in enumerate(tqdm(jobs, desc="tracks", disable=not progress)):
        def one_track(k=k, robot=robot, scene=scenes[scene_name], route=route) -> tuple[dict, dict]:
            tr = record_track(scene, ROBOTS[robot], route, lidar, cell=params["cell"], d_P=params["d_P"],
                              max_length=params["max_length"], seed=stream(seed, TRACK, k), progress=progress)
            tm = track_maps(tr, route, vocab, params["d_M"], params["min_points"])
            st = {"length_m": float(tr.s[-1]), "windows": len(tr.s), "local_maps": len(tm.truth),
                  "points": int(sum(len(p) for p in tr.points)), "cells_evaluated": int(sum(len(t) for t in tm.truth)),
                  "traversable_fraction": float(np.mean(np.concatenate(tm.truth))),
                  "labelled_cells": int(sum(m.labelled.sum() for m in tm.maps["Full"]))}
            figs = {}
            if route in FIGURE_TRACKS:
                mid = len(tm.truth) // 2
                lm = tm.maps["Full"][mid]
                figs = {f"{route}_ij": lm.ij, f"{route}_truth": tm.truth[mid], f"{route}_labelled": lm.labelled,
                        f"{route}_aerial": _top_view(scene, lm.ij, params["cell"])}
            return {"stats": st, "figure_maps": sorted(figs)}, {**track_arrays(tm), **figs}

        # Each track is saved as it is recorded; a rerun with the same arguments loads it (repro/checkpoint.py).
        value, arrays = ckpt.unit(f"track-{robot}-{route}", one_track) if ckpt is not None else one_track()
        tracks[robot, route] = track_from_arrays(route, arrays)
        stats[route] = value["stats"]
        figure_maps.update({name: arrays[name] for name in value["figure_maps"]})
    for robot, (train, tests) in EXPERIMENTS.items():
        tm = tracks[robot, train]
        out = {}
        for cname, cls in CLASSIFIERS.items():
            for ablation in ABLATIONS:
                words, labelled, group = stack_maps(tm.maps[ablation])
                model = cls(prior=params["prior"], alpha=params["alpha"],
                            n_words=vocab.select(ABLATIONS[ablation]).size).fit(words, labelled, local_map=group)
                entry = {"terrain_models": model.n_models_, "assignments": model.assignments_, "tracks": {}}
                if cname == "POS":
                    entry.update(_c_diagnostics(model))
                total = {"tp": 0, "fp": 0, "tn": 0, "fn": 0, "ignored": 0}
                for tname, _, route in tests:
                    test = tracks[robot, route]
                    cnt = evaluate(model, ablation, test)
                    entry["tracks"][tname] = {**cnt, **precision_recall_specificity(cnt)}
                    total = {k: total[k] + cnt[k] for k in total}
                    if ablation == "Full" and route in FIGURE_TRACKS:
                        mid = test.maps[ablation][len(test.truth) // 2]
                        figure_maps[f"{route}_{cname}"] = model.predict_proba(mid.words)
                entry["combined"] = {**total, **precision_recall_specificity(total)}
                out[f"{cname}/{ablation}"] = entry
        results["experiments"][robot] = {"train": train, "tests": [t[0] for t in tests], "results": out}
    results["tracks"] = stats
    results["manifest"] = {"command": "convexterrain reproduce pu", "seed": seed, "parameters": params,
                           "vocabulary": {"names": vocab.names, "increments": list(vocab.increments),
                                          "n_bins": list(vocab.n_bins), "size": vocab.size},
                           "versions": versions(), "git_revision": git_revision(),
                           "wall_time_s": round(time.perf_counter() - t0, 1)}
    return results, figure_maps


def measures_csv(results: dict) -> str:
    """One row per robot, classifier, feature set, track and measure."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["robot", "classifier", "features", "track", "precision", "recall", "specificity", "tp", "fp", "tn",
                "fn", "ignored"])
    for robot, exp in results["experiments"].items():
        for key, entry in exp["results"].items():
            cname, ablation = key.split("/")
            rows = [*entry["tracks"].items()] + ([("combined", entry["combined"])] if len(entry["tracks"]) > 1 else [])
            for tname, m in rows:
                w.writerow([robot, cname, ablation, tname] + [f"{m[k]:.4f}" for k in ("precision", "recall",
                                                                                       "specificity")]
                           + [m[k] for k in ("tp", "fp", "tn", "fn", "ignored")])
    return buf.getvalue()


def _num(v: object) -> float:
    # Undefined ratios (0/0) are stored as null / "nan" in the JSON.
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


def table1_markdown(results: dict, paper: dict | None) -> str:
    """Table I (Robot2, campus) as markdown, with the paper's values beside ours."""
    res = results["experiments"]["robot2"]["results"]
    lines = ["| Method | Measure | " + " | ".join(f"{a} (sim) | {a} (paper)" for a in ABLATIONS) + " |",
             "|---|---|" + "---|---|" * len(ABLATIONS)]
    for cname in CLASSIFIERS:
        for measure in ("precision", "recall", "specificity"):
            cells = []
            for a in ABLATIONS:
                ours = _num(res[f"{cname}/{a}"]["combined"][measure])
                theirs = paper["table1"][cname][measure][a] if paper else float("nan")
                cells.append(f"{ours:.3f} | {theirs:.3f}")
            lines.append(f"| {cname} | {measure.capitalize()} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


#: Largest extent (cells per axis) of a drawn local map: d_M = 20 m at 0.5 m cells spans ~100.
MAX_MAP_CELLS = 4096


def _at(obj: object, *keys: str) -> object:
    # obj[k1][k2]..., or None where a key is missing or a level is not an object.
    for k in keys:
        obj = obj.get(k) if isinstance(obj, dict) else None
    return obj


def _number(v: object, undefined: bool = False) -> bool:
    # A JSON number; with ``undefined``, also how the writer stores 0/0 and infinities.
    return (undefined and (v is None or v in ("nan", "inf", "-inf"))) or \
        (isinstance(v, int | float) and not isinstance(v, bool))


def read_results(path: str | Path) -> dict:
    """A ``results.json`` of this reproduction, checked for everything the tables and figures read.

    Raises
    ------
    DataError
        Not strict JSON (:func:`~convexterrain.data.results.load_results`), or a missing or
        non-numeric measure of a robot, classifier, feature set and track (an undefined
        ratio, written as "nan", is allowed); names the file.
    """
    res = load_results(path, require=("experiments",))
    for robot, (_, tests) in EXPERIMENTS.items():
        for key in (f"{c}/{a}" for c in CLASSIFIERS for a in ABLATIONS):
            entry = _at(res, "experiments", robot, "results", key)
            parts = [_at(entry, "combined")] + [_at(entry, "tracks", t[0]) for t in tests]
            if not all(isinstance(m, dict) and all(_number(m.get(k, ""), undefined=True)
                                                   for k in ("precision", "recall", "specificity")) for m in parts):
                raise DataError(f"{path}: the measures of {robot} {key} are missing or not numbers")
    return res


def read_paper_numbers(path: str | Path) -> dict:
    """The paper's numbers (``paper_repro/pu/paper_numbers.json``), checked: a number per cell of Table I."""
    paper = load_results(path, require=("table1",))
    if not all(_number(_at(paper, "table1", c, m, a)) for c in CLASSIFIERS
               for m in ("precision", "recall", "specificity") for a in ABLATIONS):
        raise DataError(f"{path}: table1 must hold a number per classifier, measure and feature set")
    return paper


def read_maps(path: str | Path) -> dict[str, np.ndarray]:
    """The maps of Figs. 4–5 (``maps.npz``), checked: per drawn track, cells ``_ij`` (n, 2) of at
    most :data:`MAX_MAP_CELLS` per axis, ``_truth``, ``_PNB``, ``_POS`` (n,) numbers, ``_aerial`` (h, w, 3)."""
    maps = load_npz(path)
    for route in FIGURE_TRACKS:
        if f"{route}_ij" not in maps:
            continue
        got = {k: maps.get(f"{route}_{k}") for k in ("ij", "aerial", "truth", "PNB", "POS")}
        if any(a is None for a in got.values()):
            raise DataError(f"{path}: track {route} needs the arrays ij, aerial, truth, PNB, POS")
        ij, n = got["ij"], len(got["ij"])
        if ij.ndim != 2 or ij.shape[1] != 2 or n == 0 or ij.dtype.kind not in "iu" \
                or np.any(np.ptp(ij, axis=0) >= MAX_MAP_CELLS) or got["aerial"].ndim != 3 \
                or got["aerial"].shape[2] != 3 or any(got[k].shape != (n,) for k in ("truth", "PNB", "POS")):
            raise DataError(f"{path}: the arrays of track {route} have inconsistent shapes or a map wider than "
                            f"{MAX_MAP_CELLS} cells")
    return maps


def draw_figures(out: Path) -> list[Path]:
    """Draw Fig. 6, Table I and the maps from ``results.json`` and ``maps.npz`` in ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    results = read_results(out / "results.json")
    paper = read_paper_numbers(PAPER_NUMBERS) if PAPER_NUMBERS.exists() else None
    written = [write_text_atomic(out / "table1.md", table1_markdown(results, paper))]
    res = results["experiments"]["robot1"]["results"]
    tracks = ["forest", "campus", "combined"]
    fig, axes = plt.subplots(3, 3, figsize=(11, 8), sharey="row")
    colours = {"PNB": "tab:blue", "POS": "tab:orange"}
    for r, measure in enumerate(("precision", "recall", "specificity")):
        for c, tname in enumerate(tracks):
            ax = axes[r, c]
            x = np.arange(len(ABLATIONS))
            for k, cname in enumerate(CLASSIFIERS):
                vals = [_num((res[f"{cname}/{a}"]["combined"] if tname == "combined" else
                              res[f"{cname}/{a}"]["tracks"][tname])[measure]) for a in ABLATIONS]
                ax.bar(x + (k - 0.5) * 0.38, vals, 0.38, color=colours[cname], label=cname)
            ax.set_xticks(x, list(ABLATIONS))
            ax.set_ylim(0, 1.05)
            if r == 0:
                ax.set_title(f"Robot1, {tname}")
            if c == 0:
                ax.set_ylabel(measure)
    fig.legend(*axes[0, 0].get_legend_handles_labels(), loc="upper right", ncols=2)
    fig.suptitle("Fig. 6 (simulated): precision, recall, specificity of PNB and POS, Full / NoRe / NoRS")
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    written.append(_save(fig, out / "fig6.png", plt))

    maps = read_maps(out / "maps.npz")
    for route, fname, title in (("robot1_forest", "fig4_forest_robot1.png", "Fig. 4 (simulated): forest, Robot1"),
                                ("robot2_campus", "fig5_campus_robot2.png", "Fig. 5 (simulated): campus, Robot2")):
        if f"{route}_ij" not in maps:
            continue
        ij = maps[f"{route}_ij"]
        aerial = maps[f"{route}_aerial"]
        fig, axes = plt.subplots(1, 4, figsize=(15, 4.4))
        refl, veg, solid = aerial[..., 0] / 255, aerial[..., 1] / 100, aerial[..., 2]
        img = np.stack([0.6 * refl + 0.6 * (solid > 0), 0.6 * refl + np.clip(veg, 0, 1) * 0.8,
                        0.6 * refl], -1)
        axes[0].imshow(np.clip(img, 0, 1).transpose(1, 0, 2), origin="lower")
        axes[0].set_title("scene (reflectance, vegetation, objects)")
        panels = [("ground truth", maps[f"{route}_truth"].astype(float)), ("PNB", maps[f"{route}_PNB"]),
                  ("POS", maps[f"{route}_POS"])]
        for ax, (name, v) in zip(axes[1:], panels):
            g, obs, _ = _grid(ij, (v > 0.5).astype(float))
            rgb = np.ones(g.shape + (3,))
            rgb[obs & (g > 0)] = (0.2, 0.7, 0.2)
            rgb[obs & (g == 0)] = (0.85, 0.2, 0.2)
            ax.imshow(rgb.transpose(1, 0, 2), origin="lower")
            ax.set_title(f"{name} (green: traversable)")
        for ax in axes:
            ax.set_xticks([])
            ax.set_yticks([])
        fig.suptitle(title)
        fig.tight_layout()
        written.append(_save(fig, out / fname, plt))
    return written


def _save(fig, path: Path, plt) -> Path:
    def write(fh) -> None:
        fig.savefig(fh, format="png", dpi=110)

    atomic_write(path, write, binary=True)
    plt.close(fig)
    return path


def _save_npz(path: Path, arrays: dict) -> Path:
    def write(fh) -> None:
        np.savez_compressed(fh, **arrays)

    return atomic_write(path, write, binary=True)


def run(args: argparse.Namespace) -> int:
    params = {**PARAMS, **(QUICK if args.quick else {})}
    out = Path(args.out) if args.out else Path("paper_repro") / "pu" / ("results_quick" if args.quick else "results")
    ckpt = Checkpoint(out, "pu", pins_from_args(args, parameters=params), fresh=getattr(args, "fresh", False))
    results, figure_maps = run_experiments(params, args.seed, progress=not args.quiet, ckpt=ckpt)
    results["manifest"]["quick"] = bool(args.quick)
    write_json_atomic(out / "results.json", results)
    write_text_atomic(out / "measures.csv", measures_csv(results))
    _save_npz(out / "maps.npz", figure_maps)
    written = draw_figures(out)
    ckpt.clear()  # every output is written: the results directory holds results only
    print(measures_csv(results), end="")
    print(f"wrote {out / 'results.json'}, {out / 'measures.csv'}, {out / 'maps.npz'}, "
          + ", ".join(str(p) for p in written))
    return 0
