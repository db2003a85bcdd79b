"""Solver comparison on the issue's reference instance (a script, not a test).

n = 4000 samples, 10 modalities of 50 features (d = 500, 4 informative), c = 5 terrain
classes, r = 2 controls, with the estimator's default intercept (a constant feature as its own
modality, docs/mathematics.md §10; ``--intercept centre`` for the earlier centred form), the full
TRAL variant λ1 = λ2 = 0.1. Prints, per solver: final F of Eq. (4), iterations, status,
wall time, how many iterations increased F, and wall time relative to the first ``mm`` entry.

    python benchmarks/bench_solvers.py [--n 4000] [--width 50] [--time-limit 600]
    python benchmarks/bench_solvers.py --solvers mm:dense,mm:pcg --max-iter 100   # the V-step solves
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from convexterrain.data.synthetic import make_tral_instance
from convexterrain.report import format_table
from convexterrain.solvers import solve
from convexterrain.tral import TRALProblem
from convexterrain.tral.intercept import INTERCEPT_MODES, intercept_data


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=4000)
    ap.add_argument("--width", type=int, default=50, help="features per modality (10 modalities)")
    ap.add_argument("--lam1", type=float, default=0.1)
    ap.add_argument("--lam2", type=float, default=0.1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--max-iter", type=int, default=500)
    ap.add_argument("--time-limit", type=float, default=600.0, help="per solver, seconds")
    ap.add_argument(
        "--solvers",
        default="paper,mm,alternating",
        help="comma-separated; mm:dense / mm:pcg pick the mm V-step's linear solver (default auto)",
    )
    ap.add_argument("--json", help="also write the rows to this JSON file")
    ap.add_argument("--intercept", default="bias", choices=INTERCEPT_MODES, help="intercept treatment (default bias)")
    args = ap.parse_args()

    ds = make_tral_instance(
        n=args.n, modality_sizes=(args.width,) * 10, n_classes=5, n_controls=2, n_informative=4, seed=args.seed
    )
    X, Y, Z, sizes = intercept_data(ds.X, ds.Y, ds.Z, ds.modality_sizes, args.intercept)
    t0 = time.perf_counter()
    problem = TRALProblem.from_arrays(X, Y, Z, sizes, args.lam1, args.lam2)
    print(f"{ds!r}\ncompression (thin QR) {time.perf_counter() - t0:.3f} s; lam1 = {args.lam1}, lam2 = {args.lam2}\n")
    rows, out = [], []
    for name in args.solvers.split(","):
        solver, _, linear = name.partition(":")
        opts = {"linear_solver": linear} if linear else {}
        t0 = time.perf_counter()
        res = solve(problem, solver, max_iter=args.max_iter, time_limit=args.time_limit, **opts)
        wall = time.perf_counter() - t0
        inc = res.increases()
        rec = {
            "solver": name,
            "objective": res.objective,
            "initial": res.history[0],
            "n_iter": res.n_iter,
            "status": res.status,
            "wall_s": wall,
            "median_iter_s": float(np.median(res.times)) if res.times else 0.0,
            "increases": len(inc),
            "largest_increase": float(max((res.history[t] - res.history[t - 1] for t in inc), default=0.0)),
            "norm_U": float(np.linalg.norm(res.U)),
        }
        out.append(rec)
    ref = next((r for r in out if r["solver"].startswith("mm")), out[0])
    for r in out:
        rows.append([r["solver"], r["objective"], r["n_iter"], r["status"], r["wall_s"], r["wall_s"] / ref["wall_s"],
                     r["median_iter_s"], r["increases"], r["largest_increase"]])
    print(format_table(["solver", "final F", "iters", "status", "wall [s]", "wall / first mm", "median iter [s]",
                        "F increases", "largest increase"], rows))
    print(f"\ninitial F (least-squares start, Algorithm 1 steps 1-2) = {out[0]['initial']:.10g}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)


if __name__ == "__main__":
    main()
