"""Theorem 1, first claim: does F of Eq. (4) decrease at every iteration?

Runs the ``paper`` (Algorithm 1 as printed), ``mm`` and ``alternating`` solvers on one
instance for a grid of λ1 = λ2 values and lists every increase of F with its iteration and
size. Exit status: 1 if a solver that claims monotone decrease (``mm``, ``alternating``)
increased F beyond its stated tolerance; the ``paper`` solver's increases are the finding
this script exists to report, listed in the JSON and on stdout, and do not fail it.

    python verification/check_objective_decrease.py [--data PATH] [--out report.json]
"""

from __future__ import annotations

import sys

from convexterrain.solvers import solve
from convexterrain.tral import TRALProblem
from convexterrain.verification.cli_support import base_parser, load_instance, progress_printer, versions
from convexterrain.verification.decrease import MONOTONE_CLAIMED, SOLVER_RTOL, family, objective_decrease
from convexterrain.verification.reports import write_json_atomic


def main(argv: list[str] | None = None) -> int:
    p = base_parser(__doc__.splitlines()[0], "verification/results/objective_decrease.json")
    p.add_argument("--grid", default="0.1,1,10,100", help="λ1 = λ2 values to run (default 0.1,1,10,100)")
    p.add_argument("--solvers", default="paper,mm,alternating")
    p.add_argument("--max-iter", type=int, default=300)
    p.add_argument("--time-limit", type=float, default=60.0, help="seconds per solver run")
    a = p.parse_args(argv)
    say = progress_printer(a.quiet)
    inst = load_instance(a.data, a.seed)
    ds = inst.dataset
    grid = [float(x) for x in a.grid.split(",") if x.strip()]
    runs, failed = [], []
    for lam in grid:
        problem = TRALProblem.from_arrays(ds.X, ds.Y, ds.Z, ds.modality_sizes, lam, lam)
        for spec in a.solvers.split(","):
            say(f"lam1 = lam2 = {lam:g}: {spec}")
            res = solve(problem, spec, tol=1e-10, max_iter=a.max_iter, time_limit=a.time_limit)
            fam = family(spec)
            rep = objective_decrease(res, rtol=SOLVER_RTOL.get(fam, 1e-9), label=f"{spec} @ lam={lam:g}")
            claims = MONOTONE_CLAIMED.get(fam, True)
            role = "check" if claims else "finding"
            if claims and not rep.ok:
                failed.append(rep.name)
            runs.append({"lam1": lam, "lam2": lam, "solver": spec, "role": role, "claims_monotone": claims,
                         "status": res.status, "n_iter": res.n_iter, "final_objective": res.objective,
                         "report": rep.to_dict()})
            print(f"[{'PASS' if rep.ok else ('FAIL' if claims else 'FINDING')}] {rep.summary}")
    payload = {"script": "verification/check_objective_decrease.py", "ok": not failed, "failed": failed,
               "rule": "exit 1 iff a solver claiming monotone decrease (mm, alternating) increased F by more than "
                       "its tolerance; the paper solver's increases are findings",
               "tolerances": SOLVER_RTOL, "data": inst.source, "versions": versions(), "runs": runs}
    write_json_atomic(a.out, payload)
    print(f"report written to {a.out}; {'PASS' if not failed else 'FAIL: ' + ', '.join(failed)}")
    return 0 if not failed else 1


if __name__ == "__main__":
    sys.exit(main())
