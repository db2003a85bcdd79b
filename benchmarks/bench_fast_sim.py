"""``fast`` against ``mm`` on the simulated dataset, whose Gram matrix is singular.

Run: ``python benchmarks/bench_fast_sim.py [--lam 0.1] [--repeats 3] [--mm-time-limit 900]``.

The default dataset (``convexterrain.repro.default_dataset()``, 4000 instances, d = 561, with
TRAL's constant feature d = 562) has colour and LBP histograms whose bins sum to one, so G =
XᵀX is singular and its spectrum runs down to rounding. This is the case the ADMM V-step of
``convexterrain/solvers/fast_admm.py`` is for. Printed: the median wall time of ``fast`` over
``--repeats`` fits, one ``mm`` fit (default stopping rule) in the same process, both objectives
and their relative difference, both certificates, and the ratio of the times. One BLAS thread.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import convexterrain as ct  # noqa: E402
from convexterrain.repro import default_dataset  # noqa: E402


def fit(ds, solver: str, lam: float, **options) -> tuple[float, ct.TRAL]:
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = ct.TRAL(lam1=lam, lam2=lam, solver=solver, **options).fit(ds.X, ds.Y, ds.terrain, ds.modality_sizes)
    return time.perf_counter() - t0, model


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--lam", type=float, default=0.1, help="λ1 = λ2 (default 0.1, the paper's)")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--mm-time-limit", type=float, default=900.0)
    args = p.parse_args()
    ds = default_dataset()
    runs = [fit(ds, "fast", args.lam) for _ in range(args.repeats)]
    t_fast, fast = statistics.median(t for t, _ in runs), runs[-1][1]
    t_mm, mm = fit(ds, "mm", args.lam, max_iter=100_000, time_limit=args.mm_time_limit)
    rf, rm = fast.result_, mm.result_
    print(f"n = {ds.X.shape[0]}, d = {ds.X.shape[1]} (+ the constant feature), λ1 = λ2 = {args.lam}")
    print(f"fast: {t_fast:.2f} s (median of {args.repeats}), F = {rf.objective:.10g}, {rf.status}, "
          f"{rf.n_iter} outer iterations, gaps V {rf.certificate['relative_v_step_gap']:.2e} "
          f"U {rf.certificate['relative_u_step_gap']:.2e} (relative), Gram: {rf.guards['gram']}")
    print(f"mm:   {t_mm:.2f} s, F = {rm.objective:.10g}, {rm.status}, {rm.n_iter} iterations")
    print(f"F(fast) − F(mm) = {(rf.objective - rm.objective) / abs(rm.objective):+.2e} relative; "
          f"mm / fast time: {t_mm / t_fast:.1f}")


if __name__ == "__main__":
    main()
