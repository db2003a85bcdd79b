"""Is F of Eq. (4) convex, as the paper's Sec. IV states? Evidence on the data (docs/mathematics.md §3).

Evaluates the scalar counterexample f(v, u) = (v − 1)² + (uv − 1)², then probes F on the
data at the origin, at Algorithm 1's least-squares start and at the final point of the
``mm`` solver: the smallest eigenvalue of the Hessian of the smooth part, and a segment
whose midpoint value exceeds the average of its end values (exact evaluations of F,
penalties included). Exit status 1 if the scalar counterexample is not flagged or no
witness is found on the data (the probe would then be broken: F is non-convex whenever
XᵀY ≠ 0).

    python verification/check_convexity.py [--data PATH] [--out report.json]
"""

from __future__ import annotations

import sys

from convexterrain.solvers import solve
from convexterrain.solvers.init import least_squares_init
from convexterrain.tral import TRALProblem
from convexterrain.verification import convexity_probe, scalar_counterexample
from convexterrain.verification.cli_support import base_parser, load_instance, progress_printer, versions
from convexterrain.verification.reports import write_json_atomic


def main(argv: list[str] | None = None) -> int:
    p = base_parser(__doc__.splitlines()[0], "verification/results/convexity.json")
    a = p.parse_args(argv)
    say = progress_printer(a.quiet)
    ds = (inst := load_instance(a.data, a.seed)).dataset
    scalar = scalar_counterexample()
    print(f"[{'PASS' if scalar.violated else 'FAIL'}] scalar counterexample: {scalar.summary}")
    problem = TRALProblem.from_arrays(ds.X, ds.Y, ds.Z, ds.modality_sizes, a.lam1, a.lam2)
    say("solving with mm for a probe point")
    res = solve(problem, "mm", tol=1e-10, max_iter=2000)
    d, c, r = problem.shape
    import numpy as np

    V0, U0 = least_squares_init(problem)
    points = [("origin", np.zeros((d, c)), np.zeros((c, r))), ("least-squares start", V0, U0),
              ("final point of mm", res.V, res.U)]
    say("probing")
    rep = convexity_probe(ds.X, ds.Y, ds.Z, ds.modality_sizes, a.lam1, a.lam2, points=points, seed=a.seed)
    for pr in rep.probes:
        print(f"  {pr['point']:<22} smallest Hessian eigenvalue {pr['eigenvalue']:.6g}; best midpoint violation "
              f"{pr['violation']:.6g}")
    print(f"[{'PASS' if rep.violated else 'FAIL'}] data: {rep.summary}")
    ok = bool(scalar.violated and rep.violated)
    wit = {k: v for k, v in rep.witness.items()}
    write_json_atomic(a.out, {"script": "verification/check_convexity.py", "ok": ok, "lam1": a.lam1, "lam2": a.lam2,
                              "data": inst.source, "versions": versions(), "scalar": scalar.to_dict(),
                              "probe": rep.to_dict(), "witness_arrays": wit})
    print(f"report written to {a.out}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
