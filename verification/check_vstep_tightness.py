"""Is the V-step certificate loose on the simulated dataset, or are the solvers inaccurate?

``convexterrain verify --sim`` could not certify Clarabel's V-step to 1e-6 (bound about
3.4e-5 relative). This script takes the V-step at the U of a converged ``mm`` run on the
default simulated dataset (default intercept, λ1 = λ2 = 0.1) and solves it four ways:
Clarabel at its defaults, Clarabel at 1e-10 tolerances (accepted even when it reports
``optimal_inaccurate``: only its objective value is used, as a witness), ``mm``'s own V and
``mm``'s V-update iterated further from it. For each point it records F, the certificate's
bound and its terms; the smallest attained F is an upper bound on the minimum and the largest
certified lower bound a lower bound, so the table shows how far each point can be from the
optimum at most (F − L*) and at least (F − best F). Each point is certified twice: with the
modelled backward error on the compressed data, and with the backward error measured on X
itself (what ``convexterrain verify`` uses; docs/mathematics.md §7, "Measured backward error").

    python verification/check_vstep_tightness.py [--mm-iters 400] [--polish 60] [--out PATH]
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from convexterrain.provenance import versions
from convexterrain.repro import default_dataset
from convexterrain.solvers import solve
from convexterrain.solvers.conic_solve import CONIC_SOLVERS, DEFAULT_OPTIONS, solve_conic
from convexterrain.solvers.mm import mm_v_update
from convexterrain.tral import TRALProblem
from convexterrain.tral.conic import v_step_problem
from convexterrain.tral.intercept import intercept_data
from convexterrain.tral.stats import LeastSquaresData
from convexterrain.verification.certificates import VStepCertifier
from convexterrain.verification.reports import write_json_atomic


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mm-iters", type=int, default=400, help="iteration cap of the full mm run (default 400)")
    ap.add_argument("--polish", type=int, default=60, help="further mm V-updates at the final U (default 60)")
    ap.add_argument("--out", default="verification/results/vstep_tightness.json")
    args = ap.parse_args(argv)
    ds = default_dataset(progress=False)
    X, Y, Z, sizes = intercept_data(ds.X, ds.Y, ds.Z, ds.modality_sizes, "bias")
    p = TRALProblem.from_arrays(X, Y, Z, sizes, 0.1, 0.1)
    t0 = time.perf_counter()
    res = solve(p, "mm", tol=1e-10, max_iter=args.mm_iters)
    print(f"mm: F = {res.objective:.12g}, {res.status} after {res.n_iter} it", file=sys.stderr)
    U = res.U
    cert = VStepCertifier(p.data, p.modality_sizes, p.lam1, p.lam2)
    measured = VStepCertifier(LeastSquaresData.raw(X, Y, Z), p.modality_sizes, p.lam1, p.lam2, measured=True)
    points = {"mm (full run)": res.V}
    points["clarabel (defaults)"] = solve_conic(v_step_problem(p.data, p.modality_sizes, p.lam1, p.lam2, U))
    step = v_step_problem(p.data, p.modality_sizes, p.lam1, p.lam2, U)
    tight = {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10, "max_iter": 500}
    step.problem.solve(solver=CONIC_SOLVERS["clarabel"], **{**DEFAULT_OPTIONS["clarabel"], **tight})
    points[f"clarabel (1e-10, status {step.problem.status})"] = np.asarray(step.variable.value, dtype=float)
    V = res.V
    for _ in range(args.polish):
        V = mm_v_update(p, V, U, 1e-10)
    points[f"mm V-update x{args.polish} more"] = V
    rows = []
    for name, Vp in points.items():
        r, m = cert.certify(Vp, U), measured.certify(Vp, U)
        rows.append({"point": name, "objective": r.objective, "bound": r.bound, "lower_bound": r.lower_bound,
                     "terms": {k: v for k, v in r.terms.items() if k != "reason"},
                     "measured": {"objective": m.objective, "bound": m.bound, "lower_bound": m.lower_bound,
                                  "terms": {k: v for k, v in m.terms.items() if k != "reason"}}})
    best = min(r["objective"] for r in rows)
    lo = max(r["lower_bound"] for r in rows)
    lo_m = max(r["measured"]["lower_bound"] for r in rows)
    print(f"{'point':40s} {'F':>18s} {'bound':>10s} {'measured':>10s} {'F - best F':>11s} {'F - L*':>10s} "
          f"{'measured':>10s}  largest terms (measured)")
    for r in rows:
        r["above_best"], r["certified_gap"] = r["objective"] - best, r["objective"] - lo
        r["measured"]["certified_gap"] = r["objective"] - lo_m
        t = r["measured"]["terms"]
        print(f"{r['point']:40s} {r['objective']:18.12f} {r['bound']:10.3g} {r['measured']['bound']:10.3g} "
              f"{r['above_best']:11.3g} {r['certified_gap']:10.3g} {r['measured']['certified_gap']:10.3g}  "
              f"perturbation {t['perturbation']:.3g}, kappa {t['kappa']:.3g}, curved {t['curved']:.3g}")
    s = cert.spec
    weakest = (s.s[s.s_low > 0][-5:] / s.smax).tolist()
    out = {"script": "verification/check_vstep_tightness.py", "best_objective": best, "best_lower_bound": lo,
           "best_lower_bound_measured": lo_m, "rows": rows, "mm_iterations": res.n_iter,
           "mm_status": res.status, "smallest_curved_singular_values_relative": weakest,
           "flat_directions": int(np.count_nonzero(s.s_low == 0)), "backward_error_relative": s.err / s.smax,
           "backward_error_relative_measured": measured.spec.err / measured.spec.smax,
           "basis_error_measured": measured.spec.basis_err,
           "seconds": time.perf_counter() - t0, "versions": versions(), "lam1": 0.1, "lam2": 0.1}
    write_json_atomic(args.out, out)
    print(f"best F {best:.12f}, best certified lower bound {lo:.12f} ({(best - lo) / best:.2g} relative; measured "
          f"{lo_m:.12f}, {(best - lo_m) / best:.2g}); wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
