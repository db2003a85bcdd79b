"""Where the ``mm`` V-step should switch from the dense dc × dc Cholesky to Kronecker-PCG.

Times one ``mm_v_update`` both ways (median of 3, one BLAS thread, same process) at the
least-squares start and at a point near exact zeros (60 mm iterations at a λ zeroing
about half the modalities, where the IRLS weights 1/(2‖a‖) span many orders and CG has
the most work), for d·c from 100 to 6000 (c = 5, 10 modalities), and prints the ratio.
``convexterrain.solvers.mm.DENSE_MAX_UNKNOWNS`` is set from this table.

    python benchmarks/bench_mm_switch.py
"""

from __future__ import annotations

import warnings

import numpy as np
from threadpoolctl import threadpool_limits

from convexterrain.data.synthetic import make_tral_instance
from convexterrain.solvers import solve
from convexterrain.solvers.init import least_squares_init
from convexterrain.solvers.mm import mm_v_update
from convexterrain.timing import median_time
from convexterrain.tral import TRALProblem
from convexterrain.tral.thresholds import modality_thresholds


def main() -> None:
    warnings.simplefilter("ignore")
    print("| d·c | point | dense [s] | pcg [s] | dense / pcg | max |V_dense − V_pcg| |")
    print("|---|---|---|---|---|---|")
    for width in (2, 5, 10, 30, 80, 120):
        ds = make_tral_instance(n=max(500, 20 * width), modality_sizes=(width,) * 10, n_classes=5, n_controls=2,
                                n_informative=4, seed=0)
        lam = float(np.median(modality_thresholds(ds.X, ds.Z, ds.modality_sizes)))
        p = TRALProblem.from_arrays(ds.X, ds.Y, ds.Z, ds.modality_sizes, lam, lam)
        near = solve(p, "mm", max_iter=60, tol=0, linear_solver="pcg")
        for label, (V, U) in (("least-squares start", least_squares_init(p)), ("near zeros", (near.V, near.U))):
            t = {ls: median_time(lambda ls=ls, p=p, V=V, U=U: mm_v_update(p, V, U, 1e-8, ls), 3)
                 for ls in ("dense", "pcg")}
            diff = np.abs(mm_v_update(p, V, U, 1e-8, "dense") - mm_v_update(p, V, U, 1e-8, "pcg")).max()
            print(f"| {10 * width * 5} | {label} | {t['dense']:.4f} | {t['pcg']:.4f} | {t['dense'] / t['pcg']:.2f} "
                  f"| {diff:.1e} |", flush=True)


if __name__ == "__main__":
    with threadpool_limits(limits=1, user_api="blas"):
        main()
