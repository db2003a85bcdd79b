"""``convexterrain sweep``: a grid of (λ1, λ2) × folds × seeds × methods, locally or on Dask."""

from __future__ import annotations

import argparse
import json

from ..errors import DataError
from .fit import _load, data_args


def _floats(text: str, name: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise DataError(f"--{name} must be comma-separated numbers, got {text!r}") from None


def _ints(text: str, name: str) -> tuple[int, ...]:
    try:
        return tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise DataError(f"--{name} must be comma-separated integers, got {text!r}") from None


def _cmd_sweep(args: argparse.Namespace) -> int:
    from ..sweep import Grid, run_sweep

    if args.scheduler and not args.scheduler.startswith(("tcp://", "tls://", "inproc://", "ucx://")):
        raise DataError(f"--scheduler must be an address like tcp://HOST:PORT, got {args.scheduler!r}")
    grid = Grid(methods=tuple(m.strip() for m in args.methods.split(",") if m.strip()),
                lam1=_floats(args.lam1_grid, "lam1-grid"), lam2=_floats(args.lam2_grid, "lam2-grid"),
                folds=args.folds, seeds=_ints(args.seeds, "seeds"), max_iter=args.max_iter)
    ds = _load(args)
    summary = run_sweep(ds, grid, args.out, n_jobs=args.jobs, scheduler=args.scheduler, progress=not args.json)
    summary["out"] = args.out
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"{summary['ran']} task(s) run, {summary['skipped']} already in {args.out}, "
              f"{len(summary['failed'])} failed; results in {args.out}")
    return 1 if summary["failed"] else 0


def register(sub) -> None:
    from ..sweep import METHODS

    p = sub.add_parser(
        "sweep", help="run a (lam1, lam2) x folds x seeds x methods grid, resumable, locally or on Dask",
        description="Fit each method for each (lam1, lam2) on the training runs of each fold (folds split by run\n"
                    "id, reshuffled by each seed) and score it on the test runs. Each finished task is appended\n"
                    "to the CSV at once (a JSON manifest beside it), so rerunning the same command resumes an\n"
                    "interrupted sweep. A failing task is reported and the others go on (exit code 1).",
        epilog="examples:\n"
               "  convexterrain sweep --data runs.npz --lam1-grid 0,0.1,1 --lam2-grid 0,0.1 --out sweep.csv\n"
               "  dask scheduler --host 127.0.0.1 --port 8786 &  dask worker tcp://127.0.0.1:8786 &\n"
               "  convexterrain sweep --data runs.npz --out sweep.csv --scheduler tcp://127.0.0.1:8786\n"
               "  convexterrain plot sweep.csv --out sweep.png")
    data_args(p)
    p.add_argument("--out", required=True, help="results CSV (appended to; NAME.manifest.json beside it)")
    p.add_argument("--methods", default="tral:mm", help=f"comma-separated, from {', '.join(METHODS)} "
                                                        "(default tral:mm)")
    p.add_argument("--lam1-grid", default="0,0.1,1", help="comma-separated lam1 values (default 0,0.1,1)")
    p.add_argument("--lam2-grid", default="0,0.1,1", help="comma-separated lam2 values (default 0,0.1,1)")
    p.add_argument("--folds", type=int, default=5, help="folds by run id (default 5)")
    p.add_argument("--seeds", default="0", help="comma-separated seeds of the fold assignment (default 0)")
    p.add_argument("--max-iter", type=int, default=500, help="iteration limit of each fit (default 500)")
    p.add_argument("--jobs", type=int, default=1, help="local worker processes via joblib (default 1)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run the tasks on this Dask distributed scheduler")
    p.set_defaults(func=_cmd_sweep)
