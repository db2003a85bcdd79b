"""``convexterrain simulate``: simulate terrain runs and write a dataset."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..sim.terrain import TERRAINS

INSTANCES_PER_RUN = 40


def _cmd_simulate(args: argparse.Namespace) -> int:
    from .. import repro

    ds = repro.simulate_dataset(
        runs_per_terrain=args.runs,
        seed=args.seed,
        width=args.width,
        height=args.height,
        # The paper's 4000 instances are 40 per run (5 terrains x 20 runs); the default keeps
        # that density so it fits every --runs (a run has at least 270 usable frames).
        n_instances=args.instances if args.instances is not None else INSTANCES_PER_RUN * args.runs * len(TERRAINS),
        progress=not args.quiet,
        n_jobs=repro.default_jobs() if args.jobs is None else args.jobs,
    )
    path = ds.save(args.out)
    print(f"wrote {path}: {ds!r}")
    if args.bag:
        bag, labels = _write_bag(args, ds.meta["n_instances"])
        print(f"wrote {bag} and {labels} (the same runs as a ROS {1 if bag.suffix == '.bag' else 2} bag)")
    return 0


def labels_path(bag: Path) -> Path:
    """Where ``simulate --bag`` puts the bag's LABELS.csv: ``NAME.labels.csv`` beside it."""
    return bag.with_name(bag.stem + ".labels.csv")


def _write_bag(args: argparse.Namespace, n_instances: int) -> tuple[Path, Path]:
    from tqdm import tqdm

    from ..ingest import write_labels, write_runs_bag
    from ..repro.terrain_dataset import plan_runs
    from ..sim.run import simulate_run

    bag = Path(args.bag)
    _, tasks, _, _ = plan_runs(args.runs, args.seed, args.width, args.height, n_instances)
    runs = ((simulate_run(p, ss, width=w, height=h), keep)
            for p, ss, w, h, keep in tqdm(tasks, desc="writing bag", unit="run", disable=args.quiet))
    segments = write_runs_bag(bag, runs, ros=1 if bag.suffix == ".bag" else 2)
    return bag, write_labels(labels_path(bag), segments)


def register(sub) -> None:
    p = sub.add_parser("simulate", help="simulate terrain runs and write a dataset",
                       description="Simulate runs over the five terrains (TRAL paper Sec. V-A), extract the ten "
                                   "feature modalities\nof the kept frames (Sec. V-B) and write a dataset (.npz).",
                       epilog="examples:\n  convexterrain simulate --out runs.npz --runs 2 --width 160 --height 120\n"
                              "  convexterrain simulate --out paper.npz   (the paper's 20 runs per terrain)\n"
                              "  convexterrain simulate --out sim.npz --runs 1 --width 96 --height 72 --bag sim.bag")
    p.add_argument("--out", required=True, help="output .npz path")
    p.add_argument("--runs", type=int, default=20, help="runs per terrain (default 20)")
    p.add_argument("--seed", type=int, default=0, help="root seed (default 0)")
    p.add_argument("--width", type=int, default=640, help="camera width in pixels (default 640)")
    p.add_argument("--height", type=int, default=480, help="camera height in pixels (default 480)")
    p.add_argument("--instances", type=int, default=None,
                   help="samples kept over all runs (default 40 per run: 4000 for the default 20 runs per terrain)")
    p.add_argument("--jobs", type=int, default=None, help="worker processes (default: the cores, at most 2)")
    p.add_argument("--bag", metavar="BAG",
                   help="also write the same runs as a ROS bag (BAG.bag: ROS 1 file, otherwise a ROS 2 folder) "
                        "and its LABELS file BAG.labels.csv, to try import-bag (simulates the runs again)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_simulate)
