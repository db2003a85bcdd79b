"""``convexterrain simulate``: simulate terrain runs and write a dataset."""

from __future__ import annotations

import argparse


def _cmd_simulate(args: argparse.Namespace) -> int:
    from .. import repro

    ds = repro.simulate_dataset(
        runs_per_terrain=args.runs,
        seed=args.seed,
        width=args.width,
        height=args.height,
        n_instances=args.instances,
        progress=not args.quiet,
        n_jobs=repro.default_jobs() if args.jobs is None else args.jobs,
    )
    path = ds.save(args.out)
    print(f"wrote {path}: {ds!r}")
    return 0



def register(sub) -> None:
    p = sub.add_parser("simulate", help="simulate terrain runs and write a dataset")
    p.add_argument("--out", required=True, help="output .npz path")
    p.add_argument("--runs", type=int, default=20, help="runs per terrain (default 20)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--instances", type=int, default=4000, help="samples kept over all runs")
    p.add_argument("--jobs", type=int, default=None, help="worker processes (default: the cores, at most 2)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_simulate)
