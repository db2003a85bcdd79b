"""Convergence study: F − F_ref versus iteration and wall time for every solver (benchopt-style).

Problems: the instance with λ1 = λ2 ∈ {0.1, 10, 100} (0.1 is the paper's value; the larger
ones are where Algorithm 1 as printed increases F). Output in ``verification/results/``:
``convergence.csv`` (one row per solver iteration), ``convergence.png`` (drawn from the
CSV: log-scale gap, the paper solver's increases marked) and ``convergence_manifest.json``
(package versions, seed, parameters, F_ref of each problem with the partial-optimality
certificate of the point attaining it), all written atomically. Exit status 1 if a
monotone solver increased F or a reference point is not a certified partial optimum.

    python verification/convergence_study.py [--data PATH] [--out-dir verification/results]
"""

from __future__ import annotations

import sys
from pathlib import Path

from convexterrain.tral import TRALProblem
from convexterrain.verification.cli_support import base_parser, load_instance, progress_printer, versions
from convexterrain.verification.decrease import MONOTONE_CLAIMED
from convexterrain.verification.reports import write_json_atomic
from convexterrain.verification.study import convergence_study, plot_from_csv, write_csv


def main(argv: list[str] | None = None) -> int:
    p = base_parser(__doc__.splitlines()[0], "verification/results/convergence_manifest.json")
    p.add_argument("--out-dir", default="verification/results")
    p.add_argument("--grid", default="0.1,10,100", help="λ1 = λ2 values (default 0.1,10,100)")
    p.add_argument("--solvers", default="paper,mm,alternating")
    p.add_argument("--max-iter", type=int, default=300)
    p.add_argument("--time-limit", type=float, default=60.0)
    a = p.parse_args(argv)
    say = progress_printer(a.quiet)
    inst = load_instance(a.data, a.seed)
    ds = inst.dataset
    grid = [float(x) for x in a.grid.split(",") if x.strip()]
    problems = [(f"lam1=lam2={lam:g}", TRALProblem.from_arrays(ds.X, ds.Y, ds.Z, ds.modality_sizes, lam, lam))
                for lam in grid]
    solvers = tuple(a.solvers.split(","))
    study = convergence_study(problems, solvers, max_iter=a.max_iter, time_limit=a.time_limit, progress=say)
    out = Path(a.out_dir)
    csv_path = write_csv(study.rows, out / "convergence.csv")
    png_path = plot_from_csv(csv_path, out / "convergence.png")
    failed = []
    for label, runs in study.runs.items():
        for spec, run in runs.items():
            if MONOTONE_CLAIMED.get(spec.split("[")[0], True) and run.get("n_increases", 0) > 0:
                failed.append(f"{label}: {spec} increased F {run['n_increases']} times")
            print(f"{label:<18} {spec:<14} {run.get('status', ''):<11} it {run.get('n_iter', '-'):>5}  "
                  f"final gap {run.get('final_gap', float('nan')):.3e}  increases {run.get('n_increases', '-')}  "
                  f"time {run.get('wall_time', float('nan')):.2f} s")
    for label, ref in study.references.items():
        part = ref["partial_optimality"]
        if not part["ok"]:
            failed.append(f"{label}: reference point not certified")
        print(f"{label:<18} F_ref = {ref['F_ref']:.12g} ({ref['attained_by']}); {part['summary']}")
    manifest = {"script": "verification/convergence_study.py", "ok": not failed, "failed": failed,
                "files": {"csv": str(csv_path), "png": str(png_path)}, "seed": a.seed, "data": inst.source,
                "solvers": list(solvers), "grid": grid, "max_iter": a.max_iter, "time_limit": a.time_limit,
                "solver_tol": 1e-10, "versions": versions(), "references": study.references, "runs": study.runs}
    write_json_atomic(out / "convergence_manifest.json", manifest)
    print(f"wrote {csv_path}, {png_path}, {out / 'convergence_manifest.json'}; {'PASS' if not failed else 'FAIL'}")
    return 0 if not failed else 1


if __name__ == "__main__":
    sys.exit(main())
