"""Do the iterates of Eq. (4) stay bounded? ‖U‖ and σ_min(V) along a long ``mm`` run.

Eq. (4) is not coercive in U: the V-terms depend on V alone and the behaviour terms on
W = VU alone, so when the representation-optimal V loses rank, F can keep falling by
shrinking V's weakest singular direction while U grows to keep VU. Centring Z (the
estimator's intercept, docs/mathematics.md §2) makes this happen: the columns of centred Z sum to
zero, so the least-squares V of Eq. (1) has V·1 = 0 and rank ≤ c − 1.

The script runs ``mm`` with no stopping test on the same generated instance three times:
raw, centred (X, Y, Z minus their means, ``TRAL(fit_intercept="centre")``) and with the
default intercept (a constant feature as its own modality, ``TRAL()``, docs/mathematics.md
§10), and records F, ‖U‖_F, ‖VU‖_F, the smallest singular value of V and the existence
certificate of §10 at the final point. It reports findings; it exits 1 only if F increased
(which would be a bug of ``mm``).

    python verification/check_boundedness.py [--data PATH] [--iters 2000] [--out report.json]
"""

from __future__ import annotations

import sys

import numpy as np

from convexterrain.solvers import solve
from convexterrain.tral import TRALProblem
from convexterrain.tral.existence import existence_certificate
from convexterrain.tral.intercept import intercept_data
from convexterrain.verification import objective_decrease
from convexterrain.verification.cli_support import base_parser, load_instance, progress_printer, versions
from convexterrain.verification.reports import write_json_atomic


def trace(problem: TRALProblem, iters: int, every: int) -> dict:
    rows = []

    def record(t: int, V: np.ndarray, U: np.ndarray, f: float, force: bool = False) -> None:
        if force or t in (1, iters) or t % every == 0:
            sv = np.linalg.svd(V, compute_uv=False)
            rows.append({"iter": t, "F": f, "norm_U": float(np.linalg.norm(U)), "norm_VU": float(np.linalg.norm(V @ U)),
                         "sigma_min_V": float(sv[-1]), "sigma_max_V": float(sv[0])})

    res = solve(problem, "mm", tol=0.0, max_iter=iters, callback=record)
    if rows[-1]["iter"] != res.n_iter:  # stopped early: F stopped changing in floating point
        record(res.n_iter, res.V, res.U, res.objective, force=True)
    dec = objective_decrease(res.history)
    ex = existence_certificate(problem, res.objective)
    return {"rows": rows, "decrease": dec.to_dict(), "ok": dec.ok, "existence": ex.summary(),
            "minimiser_exists": ex.minimiser_exists, "level": ex.level, "u_bound": ex.u_bound}


def main(argv: list[str] | None = None) -> int:
    p = base_parser(__doc__.splitlines()[0], "verification/results/boundedness.json")
    p.add_argument("--iters", type=int, default=2000)
    p.add_argument("--every", type=int, default=250)
    a = p.parse_args(argv)
    say = progress_printer(a.quiet)
    ds = (inst := load_instance(a.data, a.seed)).dataset
    out = {}
    for name, mode in {"raw": "none", "centred": "centre", "constant feature (default)": "bias"}.items():
        X, Y, Z, sizes = intercept_data(ds.X, ds.Y, ds.Z, ds.modality_sizes, mode)
        say(f"mm on the {name} data, {a.iters} iterations")
        out[name] = trace(TRALProblem.from_arrays(X, Y, Z, sizes, a.lam1, a.lam2), a.iters, a.every)
        print(f"\n{name} data (lam1 = {a.lam1}, lam2 = {a.lam2}):")
        print(f"  {'iter':>6}  {'F':>16}  {'‖U‖':>10}  {'‖VU‖':>10}  {'σ_min(V)':>10}")
        for r in out[name]["rows"]:
            print(f"  {r['iter']:>6}  {r['F']:>16.10f}  {r['norm_U']:>10.4g}  {r['norm_VU']:>10.4g}"
                  f"  {r['sigma_min_V']:>10.3e}")
        print(f"  {out[name]['existence']}")
    ok = all(v["ok"] for v in out.values())
    write_json_atomic(a.out, {"script": "verification/check_boundedness.py", "ok": ok, "lam1": a.lam1, "lam2": a.lam2,
                              "iters": a.iters, "data": inst.source, "versions": versions(), "runs": out})
    print(f"\nreport written to {a.out}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
