"""RTILE (Krebs, Pradalier, Siegwart 2010): Tests 1, 3 and 4 (Tables 3–5, Figs. 18–21) on the simulated rover.

* Test 1 (Sec. 4.1): runs A–D on controlled terrains at 10 cm/s, learning only; for each of
  the run orders ABCD, DCBA, CDAB, CADB, BADC, the share of each appearance class's samples
  in each softness and bumpiness class (Table 3).
* Test 3 (Sec. 4.3): indoors, concrete and grass-like carpets, a prior on concrete, a
  waypoint 4 m ahead and a goal 10 m ahead, 6 cm/s; the default straight path against the
  RTILE path; M^Soft (Eq. 31) and M^Dist (Eq. 30) per section over five repetitions (Table 4).
* Test 4 (Sec. 4.4): outdoors, asphalt and grass; part 1 learns both without a prior on a
  straight 10 m drive, part 2 drives to a goal 8 m ahead whose straight path is on asphalt
  (Table 5).

Everything the rover knows comes from its simulated sensors (:mod:`convexterrain.sim.rover`);
terrain names are used only to draw the figures and to say which run a class came from.
"""

from __future__ import annotations

import argparse
import json
import time
from functools import partial
from pathlib import Path

import numpy as np
from tqdm import tqdm

from .._io import atomic_write
from ..data.results import load_results
from ..errors import DataError
from ..features.rover import angular_acceleration
from ..planning.costs import EPSILON, LAMBDA_LE, RunningMidrange
from ..provenance import git_revision, versions
from ..report import format_table
from ..sim.rover import INDOOR, OUTDOOR, Rover
from ..sim.rover_world import RoverWorld
from .checkpoint import Checkpoint, pins_from_args
from .rtile_agent import Agent, Area, make_model
from .streams import stream

#: Table 3 of the paper, sequence ABCD (the others differ by one marginal class):
#: appearance class -> (softness % over classes 1–4, bumpiness % over classes 1–3).
PAPER_TABLE3 = {
    "ABCD": {1: ([100, 0, 0, 0], [100, 0, 0]), 2: ([0, 50, 50, 0], [100, 0, 0]), 3: ([0, 100, 0, 0], [0, 100, 0])},
    "DCBA": {1: ([100, 0, 0, 0], [100, 0, 0]), 2: ([0, 44.4, 50, 5.6], [100, 0, 0]), 3: ([0, 100, 0, 0], [0, 100, 0])},
    "CDAB": {1: ([100, 0, 0, 0], [100, 0, 0]), 2: ([0, 44.4, 50, 5.6], [100, 0, 0]), 3: ([0, 100, 0, 0], [0, 100, 0])},
    "CADB": {1: ([100, 0, 0, 0], [100, 0, 0]), 2: ([0, 44.4, 50, 5.6], [100, 0, 0]), 3: ([0, 100, 0, 0], [0, 100, 0])},
    "BADC": {1: ([100, 0, 0, 0], [100, 0, 0]), 2: ([0, 50, 50, 0], [94.4, 0, 5.6]), 3: ([0, 100, 0, 0], [0, 100, 0])},
}
#: Table 4 (Test 3): mean and standard deviation over five runs.
PAPER_TABLE4 = {
    "M_soft": {"section 1": (0.14, 0.02), "section 2 default": (0.42, 0.02), "section 2 RTILE": (0.24, 0.02)},
    "M_dist": {"section 1": (3.74, 0.02), "section 2 default": (6.23, 0.02), "section 2 RTILE": (6.90, 0.17)},
}
#: Table 5 (Test 4).
PAPER_TABLE5 = {
    "M_soft": {"default": (0.40, 0.04), "RTILE": (0.24, 0.02)},
    "M_dist": {"default": (7.72, 0.02), "RTILE": (8.44, 0.07)},
}

#: Test 1 runs (Sec. 4.1.1): A concrete; B one layer of grass-like carpet; C brownish carpet
#: over wooden sticks 70 cm apart; D three layers of the grass-like carpet.
TEST1_RUNS = {"A": "concrete", "B": "grass_carpet", "C": "brown_carpet_sticks", "D": "grass_carpet_3"}
SEQUENCES = ("ABCD", "DCBA", "CDAB", "CADB", "BADC")
#: y of the rover axis in Test 1: the centre of a G_l cell, so the left and right wheels run
#: in two different rows of cells.
Y_TEST1 = 0.211

#: Test 3 layout (Fig. 18 is a photograph; the sizes are ours): concrete floor, carpet 1
#: under the straight path to the first waypoint, carpet 2 beside the straight path of the
#: second section, ending 1.2 m before the goal.
TEST3_PATCHES = [("grass_carpet", (0.6, 4.6, -0.8, 0.8)), ("grass_carpet", (4.0, 8.8, 0.5, 1.7))]
TEST3_WAYPOINTS = [(4.0, 0.0), (10.0, 0.0)]
TEST3_PRIOR = ((0.0, -4.0), (3.0, -4.0))  # a few metres on concrete, away from the carpets
TEST3_AREA = (-1.0, 11.0, -2.5, 3.5)
#: Test 4 layout: part 1 (learning) along y = −5 from asphalt onto grass at x = 5; part 2 along
#: y = 0 to a goal 8 m ahead, with grass beside the straight path.
TEST4_PATCHES = [("grass", (5.0, 12.0, -8.0, -2.0)), ("grass", (-1.0, 9.5, 0.6, 5.0))]
TEST4_PART1 = [(5.0, -5.0), (10.0, -5.0)]
TEST4_GOAL = (8.0, 0.0)
TEST4_AREA = (-1.5, 9.5, -2.5, 4.0)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--seed", type=int, default=0, help="base seed of worlds and sensor noise")
    p.add_argument("--reps", type=int, default=None, help="repetitions of Tests 3 and 4 (default 5, 1 with --quick)")
    p.add_argument("--inference", choices=("peaked", "exact", "pessimistic"), default="peaked",
                   help="prediction of the softness ahead: Eq. (10) (the paper's), Eq. (7), or pessimistic")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def section_metrics(rover: Rover, lo: int, hi: int) -> tuple[float, float]:
    """(M^Soft, M^Dist) of the stream samples lo ≤ i < hi (Eqs. 31 and 30)."""
    s = rover.streams.arrays()
    alpha = angular_acceleration(s["euler"], rover.streams.dt)[lo:hi]
    m_soft = float(np.sqrt(np.sum(np.abs(alpha).mean(axis=0) ** 2)))
    xy = s["pose"][lo:hi, :2]
    if lo > 0:
        xy = np.concatenate([s["pose"][lo - 1 : lo, :2], xy])
    m_dist = float(np.sum(np.hypot(*np.diff(xy, axis=0).T)))
    return m_soft, m_dist


#: Roles of the random streams of a test: the last entry of a
#: :func:`~convexterrain.repro.streams.stream` key (test, repetition or run, role).
WORLD, PRIOR, ROVER = 1, 2, 3


# -- Test 1 ---------------------------------------------------------------------------------
def run_test1(sequence: str, seed: int) -> dict:
    model = make_model()
    origin = []  # run letter of every learned sample
    for k, letter in enumerate(sequence):
        world = RoverWorld(TEST1_RUNS[letter], seed=stream(seed, 1, ord(letter), WORLD))
        rover = Rover(world, (0.0, Y_TEST1, 0.0), seed=stream(seed, 1, k, ord(letter), ROVER), noise=INDOOR)
        agent = Agent(model, rover)
        agent.go_to((5.0, Y_TEST1), speed=0.10)
        lab = agent.learn()
        origin += [letter] * len(lab.get("appearance", []))
    app = model.labels_["appearance"]
    rows = []
    for k in range(1, model.remote.n_classes + 1):
        m = app == k
        comp = {r: int(np.sum(np.array(origin)[m] == r)) for r in sorted(set(sequence))}
        row = {"appearance_class": k, "n": int(m.sum()), "runs": {r: c for r, c in comp.items() if c}}
        for local in ("softness", "bumpiness"):
            P = model.p_local_given_remote(local)[k]
            row[local] = [round(100 * float(v), 1) for v in P]  # column 0 is the unknown class
        rows.append(row)
    return {
        "sequence": sequence,
        "samples": len(app),
        "classes": {n: s.describe() for n, s in model.subspaces.items()},
        "table": rows,
        "association": {n: model.association(n).tolist() for n in ("softness", "bumpiness")},
    }


# -- Tests 3 and 4 --------------------------------------------------------------------------
def _drive(agent: Agent, waypoints, speed: float, learn: bool) -> list[tuple[int, int]]:
    sections = []
    for wp in waypoints:
        lo = agent.rover.n_samples
        agent.go_to(wp, speed=speed, images=learn or agent.predict)
        sections.append((lo, agent.rover.n_samples))
        if learn:
            agent.learn()
    return sections


def start_pose(rep: int, seed: int) -> tuple[float, float, float]:
    """Start of repetition ``rep``: the rover is put down by hand, within a few cm and a degree
    of (0, 0, 0); the default and the RTILE run of a repetition start from the same pose."""
    rng = np.random.default_rng([seed, rep, 5])
    dx, dy = 0.02 * rng.standard_normal(2)
    return float(dx), float(dy), float(np.radians(1.0) * rng.standard_normal())


def run_test3(rep: int, seed: int, rtile: bool, inference: str = "peaked") -> dict:
    world = RoverWorld("concrete", TEST3_PATCHES, seed=stream(seed, 3, 0, WORLD))  # one room for every repetition
    model = make_model()
    # M^m of Eq. (28) runs over all RTI experienced since the beginning of the test, the prior
    # drive (Test 3) or the learning part (Test 4) included.
    midrange = RunningMidrange()
    if rtile:  # the prior: a few metres on concrete
        prior = Agent(model, Rover(world, (*TEST3_PRIOR[0], 0.0), seed=stream(seed, 3, rep, PRIOR), noise=INDOOR),
                      midrange=midrange)
        prior.go_to(TEST3_PRIOR[1], speed=0.06)
        prior.learn()
    rover = Rover(world, start_pose(rep, seed), seed=stream(seed, 3, rep, ROVER), noise=INDOOR)
    agent = Agent(model, rover, Area.around(*TEST3_AREA), predict=rtile, midrange=midrange, inference=inference)
    sections = _drive(agent, TEST3_WAYPOINTS, 0.06, learn=rtile)
    return _result(agent, sections)


def run_test4(rep: int, seed: int, rtile: bool, inference: str = "peaked") -> dict:
    world = RoverWorld("asphalt", TEST4_PATCHES, seed=stream(seed, 4, 0, WORLD))
    model = make_model()
    midrange = RunningMidrange()
    if rtile:  # part 1: learn asphalt and grass without a prior
        part1 = Agent(model, Rover(world, (0.0, -5.0, 0.0), seed=stream(seed, 4, rep, PRIOR), noise=OUTDOOR),
                      midrange=midrange)
        _drive(part1, TEST4_PART1, 0.06, learn=True)
    rover = Rover(world, start_pose(rep, seed), seed=stream(seed, 4, rep, ROVER), noise=OUTDOOR)
    agent = Agent(model, rover, Area.around(*TEST4_AREA), predict=rtile, midrange=midrange, inference=inference)
    sections = _drive(agent, [TEST4_GOAL], 0.06, learn=rtile)
    return _result(agent, sections)


def _result(agent: Agent, sections) -> dict:
    rover = agent.rover
    out = {
        "sections": [dict(zip(("M_soft", "M_dist"), section_metrics(rover, lo, hi))) for lo, hi in sections],
        "path": np.round(rover.streams.arrays()["pose"][::25, :2], 4).tolist(),  # every 0.5 s
    }
    if agent.predict:
        out["prediction_map"] = np.round(agent.lam, 6).tolist()  # Σ r_p per G_l cell (Figs. 19, 21)
        out["speed_map"] = np.round(agent.r, 6).tolist()  # E* propagation speeds r(c_e)
        out["classes"] = {n: s.describe() for n, s in agent.model.subspaces.items()}
    return out


def _stats(values) -> list[float]:
    v = np.asarray(values, dtype=float)
    return [float(v.mean()), float(v.std(ddof=1)) if len(v) > 1 else 0.0]


def summarise(res: dict) -> dict:
    t3d, t3r = res["test3"]["default"], res["test3"]["rtile"]
    t4d, t4r = res["test4"]["default"], res["test4"]["rtile"]
    table4 = {
        m: {
            "section 1": _stats([r["sections"][0][m] for r in t3r]),
            "section 2 default": _stats([r["sections"][1][m] for r in t3d]),
            "section 2 RTILE": _stats([r["sections"][1][m] for r in t3r]),
        }
        for m in ("M_soft", "M_dist")
    }
    table5 = {
        m: {"default": _stats([r["sections"][0][m] for r in t4d]), "RTILE": _stats([r["sections"][0][m] for r in t4r])}
        for m in ("M_soft", "M_dist")
    }
    return {"table4": table4, "table5": table5}


def tables_text(res: dict, summary: dict) -> str:
    out = [
        "Table 3 (Test 1): share [%] of each appearance class's samples in each softness / bumpiness class",
        "(column 0 is the unknown class; 'runs' says which runs the samples came from)",
        "",
    ]
    for t in res["test1"]:
        rows = []
        for r in t["table"]:
            rows.append(
                [
                    t["sequence"],
                    r["appearance_class"],
                    r["n"],
                    " ".join(f"{k}:{v}" for k, v in r["runs"].items()),
                    " ".join(f"{v:5.1f}" for v in r["softness"]),
                    " ".join(f"{v:5.1f}" for v in r["bumpiness"]),
                ]
            )
        out.append(format_table(["sequence", "app.", "n", "runs", "softness 0..C", "bumpiness 0..C"], rows))
        out.append("")
    for name, key, paper in (
        ("Table 4 (Test 3)", "table4", PAPER_TABLE4),
        ("Table 5 (Test 4)", "table5", PAPER_TABLE5),
    ):
        rows = []
        for m in ("M_soft", "M_dist"):
            for col, (mean, sd) in summary[key][m].items():
                pm, ps = paper[m][col]
                rows.append([m, col, round(mean, 3), round(sd, 3), pm, ps])
        out.append(f"{name}: ours (mean, std over repetitions) beside the paper's")
        out.append(format_table(["metric", "column", "mean", "std", "paper mean", "paper std"], rows))
        out.append("")
    return "\n".join(out)


def layout() -> dict:
    """Carpet / grass patches, drawn area and prediction-map extent (metres) of Tests 3 and 4."""
    from .rtile_agent import CELL_SIZE

    out = {}
    for test, patches, area in (("test3", TEST3_PATCHES, TEST3_AREA), ("test4", TEST4_PATCHES, TEST4_AREA)):
        a = Area.around(*area)
        out[test] = {"patches": [list(box) for _, box in patches], "area": list(area),
                     "map_extent": [a.i0 * CELL_SIZE, a.i1 * CELL_SIZE, a.j0 * CELL_SIZE, a.j1 * CELL_SIZE]}
    return out


#: Largest prediction map read back (cells per axis); the test areas span a few hundred.
MAX_MAP_CELLS = 4096


def read_results(path: str | Path) -> dict:
    """A ``results.json`` of this reproduction, checked for what the figures read: for Tests 3
    and 4, each run's path of finite (x, y) points, and a finite 2-D prediction map of at most
    :data:`MAX_MAP_CELLS` cells per axis for the last RTILE run.

    Raises
    ------
    DataError
        Not strict JSON (:func:`~convexterrain.data.results.load_results`) or not those
        arrays; names the file.
    """
    res = load_results(path, require=("test1", "test3", "test4"))

    def finite_2d(obj: object, what: str, columns: int | None) -> None:
        # A path has 2 columns; a map (columns None) is at most MAX_MAP_CELLS on each axis.
        try:
            a = np.asarray(obj, dtype=float)
        except (TypeError, ValueError, OverflowError):
            a = np.empty(0)
        if a.ndim != 2 or a.size == 0 or not np.isfinite(a).all() or \
                (a.shape[1] != columns if columns else max(a.shape) > MAX_MAP_CELLS):
            raise DataError(f"{path}: {what} is not a finite 2-D array of the expected shape")

    for test in ("test3", "test4"):
        runs = {kind: res[test].get(kind) if isinstance(res[test], dict) else None for kind in ("default", "rtile")}
        if not all(isinstance(r, list) and r and all(isinstance(x, dict) for x in r) for r in runs.values()):
            raise DataError(f"{path}: {test} must hold lists of default and rtile runs")
        for kind, rs in runs.items():
            for i, r in enumerate(rs):
                finite_2d(r.get("path"), f"{test} {kind} run {i} path", 2)
        finite_2d(runs["rtile"][-1].get("prediction_map"), f"{test} rtile prediction map", None)
    return res


def draw_figures(results_path: Path, out: Path) -> list[Path]:
    """Figs. 18–21 from the saved results file: the paths, and the final prediction maps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    from .rtile_agent import CELL_SIZE

    res = read_results(results_path)
    written = []
    for test, patches, area, fig_paths, fig_map in (
        ("test3", TEST3_PATCHES, TEST3_AREA, "fig18_test3_paths.png", "fig19_test3_prediction_map.png"),
        ("test4", TEST4_PATCHES, TEST4_AREA, "fig20_test4_paths.png", "fig21_test4_prediction_map.png"),
    ):
        fig, ax = plt.subplots(figsize=(8, 4.5))
        for _, (x0, x1, y0, y1) in patches:
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, color="tab:green", alpha=0.25, lw=0))
        for kind, style in (("default", "tab:red"), ("rtile", "tab:blue")):
            for i, r in enumerate(res[test][kind]):
                p = np.asarray(r["path"])
                ax.plot(p[:, 0], p[:, 1], color=style, lw=1, label=kind if i == 0 else None)
        ax.set_xlim(area[0], area[1])
        ax.set_ylim(area[2], area[3])
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(f"{test}: default (straight) and RTILE paths; green: carpet / grass")
        ax.legend(loc="lower right")
        written.append(out / fig_paths)
        atomic_write(
            written[-1], lambda fh, f=fig: f.savefig(fh, format="png", dpi=120, bbox_inches="tight"), binary=True
        )
        plt.close(fig)
        lam = np.asarray(res[test]["rtile"][-1]["prediction_map"])
        a = Area.around(*area)
        extent = (a.i0 * CELL_SIZE, a.i1 * CELL_SIZE, a.j0 * CELL_SIZE, a.j1 * CELL_SIZE)
        fig, ax = plt.subplots(figsize=(8, 4.5))
        vmax = max(float(np.abs(lam).max()), 1e-9)
        im = ax.imshow(lam.T, origin="lower", extent=extent, cmap="BrBG", vmin=-vmax, vmax=vmax)
        for _, (x0, x1, y0, y1) in patches:
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ec="k", lw=0.8, ls="--"))
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(f"{test}: final prediction map, sum of the rewards r_p per G_l cell (last RTILE run)")
        fig.colorbar(im, ax=ax, shrink=0.8)
        written.append(out / fig_map)
        atomic_write(
            written[-1], lambda fh, f=fig: f.savefig(fh, format="png", dpi=120, bbox_inches="tight"), binary=True
        )
        plt.close(fig)
    return written



def _manifest(args: argparse.Namespace, seconds: float, rev: str | None) -> dict:
    from .rtile_agent import BOUNDS, MIN_PIXELS, MIN_SEGMENT, MIN_SUBPIXELS, N_NEW, R0

    return {
        "reproduction": "rtile",
        "quick": bool(args.quick),
        "seed": args.seed,
        "inference": args.inference,
        "reps": args.reps,
        "git_revision": rev,
        "versions": versions(),
        "seconds": round(seconds, 1),
        "parameters": {
            "bounds": BOUNDS,
            "uniform_density": {n: sub.uniform_density for n, sub in make_model().subspaces.items()},
            "n_new": N_NEW,
            "min_pixels": MIN_PIXELS,
            "min_subpixels": MIN_SUBPIXELS,
            "min_segment": MIN_SEGMENT,
            "r0": R0,
            "epsilon": EPSILON,
            "lambda_le": LAMBDA_LE,
        },
    }


def run(args: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    rev = git_revision()  # before the results (possibly tracked files) are rewritten
    out = Path(args.out or "paper_repro/rtile/results")
    if args.reps is None:
        args.reps = 1 if args.quick else 5
    sequences = SEQUENCES[:1] if args.quick else SEQUENCES
    jobs = [("test1", s, None) for s in sequences]
    jobs += [(t, rep, kind) for t in ("test3", "test4") for rep in range(args.reps) for kind in ("default", "rtile")]
    res: dict = {"test1": [], "test3": {"default": [], "rtile": []}, "test4": {"default": [], "rtile": []}}
    # Each test / repetition is saved as it finishes; a rerun with the same arguments loads
    # the finished ones instead of driving them again (repro/checkpoint.py).
    ckpt = Checkpoint(out, "rtile", pins_from_args(args), fresh=getattr(args, "fresh", False))
    for test, what, kind in tqdm(jobs, desc="rtile", disable=args.no_progress):
        key = f"{test}-{what}" if test == "test1" else f"{test}-rep{what}-{kind}"
        fn = run_test1 if test == "test1" else run_test3 if test == "test3" else run_test4
        call = partial(fn, what, args.seed) if test == "test1" else \
            partial(fn, what, args.seed, kind == "rtile", args.inference)
        unit = ckpt.unit(key, call)[0]
        (res["test1"] if test == "test1" else res[test][kind]).append(unit)
    summary = summarise(res)
    res["summary"] = summary
    res["layout"] = layout()  # what `convexterrain plot results.json` needs to draw the patches and map extent
    paper = {"table3": PAPER_TABLE3, "table4": PAPER_TABLE4, "table5": PAPER_TABLE5}
    atomic_write(out / "paper_numbers.json", lambda fh: json.dump(paper, fh, indent=1), binary=False)
    results_path = out / "results.json"
    atomic_write(results_path, lambda fh: json.dump(res, fh), binary=False)
    text = tables_text(res, summary)
    atomic_write(out / "tables.txt", lambda fh: fh.write(text + "\n"), binary=False)
    figs = draw_figures(results_path, out)
    manifest = _manifest(args, time.perf_counter() - t0, rev)
    manifest["files"] = ["results.json", "tables.txt", "paper_numbers.json"] + [f.name for f in figs]
    atomic_write(out / "manifest.json", lambda fh: json.dump(manifest, fh, indent=2), binary=False)
    ckpt.clear()  # every output is written: the results directory holds results only
    print(text)
    print(f"wrote {results_path}, {out / 'tables.txt'}, {len(figs)} figures and {out / 'manifest.json'}")
    return 0
