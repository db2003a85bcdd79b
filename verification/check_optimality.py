"""Certify the solvers' final points and the convex steps (docs/mathematics.md §7).

For each solver (``mm``, ``alternating``, and ``paper`` as a finding) the final (V, U) gets a
partial-optimality certificate (V given U, U given V) and per-modality KKT residuals. The
three convex steps are also solved directly by every step solver (Clarabel, SCS, mm; OSQP
where the step is a QP) and each solution certified: the V-step at the final U of ``mm``,
the U-step at its V, and Eq. (3). Exit status 1 if any step solution or the final point of
a converged monotone solver fails its certificate.

    python verification/check_optimality.py [--data PATH] [--out report.json]
"""

from __future__ import annotations

import sys

from convexterrain.errors import SolverError
from convexterrain.solvers import representation_learning, solve, solve_u_step, solve_v_step
from convexterrain.tral import TRALProblem
from convexterrain.verification import certify_representation, certify_u_step, certify_v_step, kkt_v_step
from convexterrain.verification.cli_support import base_parser, load_instance, progress_printer, versions
from convexterrain.verification.partial import certify_partial_problem
from convexterrain.verification.reports import write_json_atomic


def main(argv: list[str] | None = None) -> int:
    p = base_parser(__doc__.splitlines()[0], "verification/results/optimality.json")
    p.add_argument("--rtol", type=float, default=1e-6, help="certificate tolerance, relative to max(1, |F|)")
    p.add_argument("--time-limit", type=float, default=120.0)
    a = p.parse_args(argv)
    say = progress_printer(a.quiet)
    ds = (inst := load_instance(a.data, a.seed)).dataset
    X, Y, Z, sizes, l1, l2 = ds.X, ds.Y, ds.Z, ds.modality_sizes, a.lam1, a.lam2
    problem = TRALProblem.from_arrays(X, Y, Z, sizes, l1, l2)
    failed, out = [], {"final_points": {}, "steps": {}}
    finals = {}
    for spec in ("paper", "mm", "alternating"):
        say(f"solving with {spec}")
        res = solve(problem, spec, tol=1e-10, max_iter=2000, time_limit=a.time_limit)
        finals[spec] = res
        part = certify_partial_problem(problem, res.V, res.U, a.rtol, label=spec)
        kkt = kkt_v_step(res.V, res.U, X, Y, Z, sizes, l1, l2, names=ds.modality_names)
        must = spec != "paper" and res.converged
        if must and not part.ok:
            failed.append(part.name)
        tag = "PASS" if part.ok else ("FAIL" if must else "FINDING")
        print(f"[{tag}] {spec} ({res.status}, {res.n_iter} it): {part.summary}")
        print(f"       {kkt.summary}")
        out["final_points"][spec] = {"status": res.status, "n_iter": res.n_iter, "must_certify": must,
                                     "partial": part.to_dict(), "kkt": kkt.to_dict()}
    U, V = finals["mm"].U, finals["mm"].V
    checks = [
        ("v_step", ("clarabel", "scs", "mm") + (("osqp",) if l1 == l2 == 0 else ()),
         lambda s: solve_v_step(X, Y, Z, U, sizes, l1, l2, solver=s),
         lambda Vs: certify_v_step(Vs, U, X, Y, Z, sizes, l1, l2, rtol=a.rtol)),
        ("u_step", ("clarabel", "scs", "mm") + (("osqp",) if l2 == 0 else ()),
         lambda s: solve_u_step(X, Y, V, sizes, l2, solver=s),
         lambda Us: certify_u_step(V, Us, X, Y, sizes, l2, rtol=a.rtol)),
        ("eq3", ("clarabel", "scs", "mm") + (("osqp",) if l1 == 0 else ()),
         lambda s: representation_learning(X, Z, sizes, l1, solver=s),
         lambda Vs: certify_representation(Vs, X, Z, sizes, l1, rtol=a.rtol)),
    ]
    for step, solvers, run, certify in checks:
        for s in solvers:
            say(f"{step} with {s}")
            try:
                rep = certify(run(s))
            except SolverError as exc:
                failed.append(f"{step}[{s}]")
                out["steps"][f"{step}[{s}]"] = {"error": str(exc)}
                print(f"[FAIL] {step}[{s}]: {exc}")
                continue
            if not rep.ok:
                failed.append(f"{step}[{s}]")
            print(f"[{'PASS' if rep.ok else 'FAIL'}] {step}[{s}]: {rep.summary}")
            out["steps"][f"{step}[{s}]"] = rep.to_dict()
    payload = {"script": "verification/check_optimality.py", "ok": not failed, "failed": failed, "rtol": a.rtol,
               "lam1": l1, "lam2": l2, "data": inst.source, "versions": versions(), **out}
    write_json_atomic(a.out, payload)
    print(f"report written to {a.out}; {'PASS' if not failed else 'FAIL: ' + ', '.join(failed)}")
    return 0 if not failed else 1


if __name__ == "__main__":
    sys.exit(main())
