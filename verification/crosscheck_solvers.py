"""Run every solver on one problem and compare: objective values, iterate distances, certificates.

Solvers: paper, mm, alternating with Clarabel and SCS, alternating with OSQP (only where
every step is a QP, λ1 = λ2 = 0: otherwise "not applicable") and fast (reported "not
available" while it raises NotImplementedError). The V-step at the best U is solved by
each step solver. Exit status 1 if the step solvers disagree beyond their certified bounds
or a step solution is not certified; different full-problem optima are findings (F is
biconvex).

    python verification/crosscheck_solvers.py [--data PATH] [--out report.json]
"""

from __future__ import annotations

import sys

from convexterrain.tral import TRALProblem
from convexterrain.verification.cli_support import base_parser, load_instance, progress_printer, versions
from convexterrain.verification.crosscheck import crosscheck_solvers
from convexterrain.verification.reports import fmt, write_json_atomic

SOLVERS = ("paper", "mm", "alternating[clarabel]", "alternating[scs]", "alternating[osqp]", "fast")


def main(argv: list[str] | None = None) -> int:
    p = base_parser(__doc__.splitlines()[0], "verification/results/crosscheck.json")
    p.add_argument("--time-limit", type=float, default=120.0)
    a = p.parse_args(argv)
    say = progress_printer(a.quiet)
    ds = (inst := load_instance(a.data, a.seed)).dataset
    problem = TRALProblem.from_arrays(ds.X, ds.Y, ds.Z, ds.modality_sizes, a.lam1, a.lam2)
    opts = {s: {"tol": 1e-10, "max_iter": 2000, "time_limit": a.time_limit} for s in SOLVERS if s != "fast"}
    rep = crosscheck_solvers(problem, SOLVERS, solver_options=opts, progress=say)
    print(f"{'solver':<24}{'status':<16}{'F':>16}{'F - best':>12}{'dist V':>11}{'dist VU':>11}"
          f"{'V|U bound':>11}{'U|V bound':>11}  partial optimum")
    for r in rep.rows:
        if r["status"] != "ok":
            print(f"{r['solver']:<24}{r['status']:<16}")
            continue
        print(f"{r['solver']:<24}{r['stop']:<16}{r['objective']:>16.10g}{fmt(r['gap_to_best']):>12}"
              f"{fmt(r['V_distance_to_best']):>11}{fmt(r['W_distance_to_best']):>11}{fmt(r['v_step_bound']):>11}"
              f"{fmt(r['u_step_bound']):>11}  {'yes' if r['partial_optimum'] else 'NO'}")
    print("V-step at the best U:")
    for s in rep.steps:
        if s["status"] != "ok":
            print(f"  {s['solver']:<10}{s['status']}")
        else:
            print(f"  {s['solver']:<10}F = {s['objective']:.12g}  bound {fmt(s['bound'])}  "
                  f"{'certified' if s['certified'] else 'NOT certified'}  ({s['seconds']:.2f} s)")
    write_json_atomic(a.out, {"script": "verification/crosscheck_solvers.py", "ok": rep.ok, "lam1": a.lam1,
                              "lam2": a.lam2, "data": inst.source, "versions": versions(), "report": rep.to_dict()})
    print(f"[{'PASS' if rep.ok else 'FAIL'}] {rep.summary}\nreport written to {a.out}")
    return 0 if rep.ok else 1


if __name__ == "__main__":
    sys.exit(main())
