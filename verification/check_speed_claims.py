"""Timing evidence for the paper's speed claims (Sec. IV "quadratic complexity", Sec. V-E 80 Hz).

Measured on this machine, at the paper's feature dimension d = 561 (ten modalities,
:class:`convexterrain.features.FeatureConfig` defaults), c = 5 terrains, r = 2 controls:

* prediction rate: ŷ = Wᵀx (Eq. 6) with W = VU, one frame at a time and in batches;
* fit time: a full ``paper``, ``mm`` and ``alternating`` fit on n samples (the rate at
  which a *whole training* could be repeated);
* per-iteration time of Algorithm 1 (steps 4–8) and of ``mm`` versus d, with the
  fitted log-log slope (the paper claims steps 6–7 cost "quadratic complexity").

Exit status 1 only if a measurement could not be made. The numbers are written to JSON.

    python verification/check_speed_claims.py [--out verification/results/speed.json]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

from convexterrain.data.synthetic import make_tral_instance
from convexterrain.provenance import versions
from convexterrain.solvers import solve
from convexterrain.solvers.mm import mm_u_update, mm_v_update
from convexterrain.solvers.paper import paper_u_update, paper_v_update
from convexterrain.timing import median_time
from convexterrain.tral import TRALProblem
from convexterrain.verification.reports import write_json_atomic

SIZES_561 = (90, 90, 59, 80, 48, 48, 48, 48, 30, 20)  # ten modalities, d = 561 (sizes illustrative)



def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default="verification/results/speed.json")
    p.add_argument("--n", type=int, default=3000, help="training samples for the fit timings")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--max-iter", type=int, default=500, help="iteration cap of each fit (default 500)")
    a = p.parse_args(argv)
    out: dict = {"script": "verification/check_speed_claims.py", "versions": versions(), "cpu_count": os.cpu_count(),
                 "blas_threads_env": {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")}}
    ds = make_tral_instance(n=a.n, modality_sizes=SIZES_561, n_classes=5, n_controls=2, seed=a.seed)
    prob = TRALProblem.from_arrays(ds.X, ds.Y, ds.Z, ds.modality_sizes, 0.1, 0.1)
    fits = {}
    for spec, kw in (("paper", {}), ("mm", {}), ("alternating", {"time_limit": 120.0})):
        t0 = time.perf_counter()
        res = solve(prob, spec, tol=1e-8, max_iter=a.max_iter, **kw)
        fits[spec] = {"seconds_total": time.perf_counter() - t0, "seconds_iterations": res.wall_time,
                      "n_iter": res.n_iter, "status": res.status, "objective": res.objective,
                      "per_iteration_ms": 1e3 * res.wall_time / max(res.n_iter, 1)}
        print(f"fit {spec:<12} n={a.n} d=561: {fits[spec]['seconds_total']:.2f} s total, {res.n_iter} iterations "
              f"({res.status}), {fits[spec]['per_iteration_ms']:.1f} ms/iteration, F = {res.objective:.6g}")
    t0 = time.perf_counter()
    TRALProblem.from_arrays(ds.X, ds.Y, ds.Z, ds.modality_sizes, 0.1, 0.1)
    fits["setup_qr_seconds"] = time.perf_counter() - t0
    out["fits"] = fits
    W = res.V @ res.U  # the last fit's behaviour map (any W of this shape times the same)
    x = ds.X[0].copy()
    t_one = median_time(lambda: W.T @ x, 20000)
    batch = ds.X[:1000]
    t_batch = median_time(lambda: batch @ W, 200) / batch.shape[0]
    out["prediction"] = {"seconds_per_frame": t_one, "rate_hz_single": 1.0 / t_one,
                         "seconds_per_frame_batched": t_batch, "rate_hz_batched": 1.0 / t_batch}
    print(f"prediction yhat = W^T x (d=561, r=2): {t_one * 1e6:.2f} us per frame -> {1 / t_one:,.0f} Hz one at a "
          f"time; {t_batch * 1e9:.0f} ns per frame -> {1 / t_batch:,.0f} Hz in batches of 1000")
    rows = []
    for d_each in (5, 10, 20, 40, 80):
        sizes = (d_each,) * 10
        dsd = make_tral_instance(n=2000, modality_sizes=sizes, n_classes=5, n_controls=2, seed=a.seed)
        pd = TRALProblem.from_arrays(dsd.X, dsd.Y, dsd.Z, sizes, 0.1, 0.1)
        V0, U0 = solve(pd, "mm", max_iter=1).V, solve(pd, "mm", max_iter=1).U
        _ = pd.data.gram  # cached Gram, as inside the solvers after the first iteration
        reps = 5 if d_each <= 40 else 3
        t_paper = median_time(lambda pd=pd, V0=V0, U0=U0: paper_u_update(pd, paper_v_update(pd, V0, U0, 1e-8)), reps)
        t_mm = median_time(lambda pd=pd, V0=V0, U0=U0: mm_u_update(pd, mm_v_update(pd, V0, U0, 1e-8), U0, 1e-8), reps)
        rows.append({"d": 10 * d_each, "paper_iteration_s": t_paper, "mm_iteration_s": t_mm})
        print(f"d = {10 * d_each:4d}: paper iteration {t_paper * 1e3:8.2f} ms, mm iteration {t_mm * 1e3:9.2f} ms")
    dd = np.log([r["d"] for r in rows])
    big = slice(2, None)  # slopes over the three largest d, where the O(d^k) term dominates overheads
    slope_paper = float(np.polyfit(dd[big], np.log([r["paper_iteration_s"] for r in rows])[big], 1)[0])
    slope_mm = float(np.polyfit(dd[big], np.log([r["mm_iteration_s"] for r in rows])[big], 1)[0])
    out["complexity"] = {"rows": rows, "loglog_slope_paper": slope_paper, "loglog_slope_mm": slope_mm,
                         "slope_fit_over_d": [r["d"] for r in rows][big]}
    print(f"log-log slope of time per iteration vs d (d = 200..800): paper {slope_paper:.2f}, mm {slope_mm:.2f}")
    write_json_atomic(a.out, out)
    print(f"report written to {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
