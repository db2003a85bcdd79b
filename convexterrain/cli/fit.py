"""``convexterrain demo`` and ``convexterrain fit``: fit TRAL with several solvers and compare."""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence

import numpy as np

from ..errors import DataError

_DEMO = {"n": 1000, "modality_sizes": (12,) * 10, "n_classes": 5, "n_controls": 2, "n_informative": 4}


def _demo_dataset(seed: int):
    from ..data.synthetic import make_tral_instance

    return make_tral_instance(seed=seed, **_DEMO)


def _load(args: argparse.Namespace):
    from ..data import load_dataset

    if args.sim:
        if args.data:
            raise DataError("give either --data or --sim, not both")
        from ..repro import default_dataset

        return default_dataset(progress=not args.json)
    return _demo_dataset(args.seed) if args.data is None else load_dataset(args.data)


def _fit_report(ds, lam1: float, lam2: float, solvers: Sequence[str], max_iter: int,
                estimators: dict | None = None) -> dict:
    """The comparison report; each fitted estimator is also put in ``estimators`` (by solver) if given."""
    from ..estimators import TRAL

    fits = {}
    for name in solvers:
        try:
            est = TRAL(lam1=lam1, lam2=lam2, solver=name, max_iter=max_iter).fit(
                ds.X, ds.Y, ds.terrain, ds.modality_sizes
            )
        except NotImplementedError as exc:
            fits[name] = {"error": str(exc)}
            continue
        if estimators is not None:
            estimators[name] = est
        res = est.result_
        fits[name] = {
            "objective": res.objective,
            "terms": _terms(est, ds),
            "n_iter": res.n_iter,
            "status": res.status,
            "increases": len(res.increases()),
            "wall_time_s": res.wall_time,
            "train_rmse": float(np.sqrt(np.mean((est.predict(ds.X) - ds.Y) ** 2))),
            "train_terrain_accuracy": float(np.mean(est.predict_terrain(ds.X) == ds.terrain)),
            "modality_importance": {k: v.tolist() for k, v in est.modality_importance_.items()},
        }
    return {"dataset": repr(ds), "lam1": lam1, "lam2": lam2, "modalities": list(ds.modality_names), "fits": fits}


def _terms(est, ds) -> dict:
    from ..tral.objective import objective_terms
    from ..tral.stats import LeastSquaresData

    data = LeastSquaresData.raw(*est.problem_arrays(ds.X, ds.Y, ds.terrain))
    V, U, sizes = est.problem_solution()
    return objective_terms(V, U, data, sizes, est.lam1, est.lam2).as_dict()


def _print_fit_report(rep: dict) -> None:
    from ..report import format_table

    print(rep["dataset"])
    print(f"Eq. (4) with lam1 = {rep['lam1']}, lam2 = {rep['lam2']} "
          "(intercept: a constant feature, docs/mathematics.md §10)\n")
    rows = []
    for name, f in rep["fits"].items():
        if "error" in f:
            rows.append([name, "n/a", "", "", "", "", ""])
            continue
        rows.append([name, f["objective"], f["n_iter"], f["status"], f["increases"], f["wall_time_s"], f["train_rmse"]])
    print(format_table(["solver", "F(V,U)", "iters", "status", "F increases", "time [s]", "train RMSE"], rows))
    best = min((f for f in rep["fits"].values() if "error" not in f), key=lambda f: f["objective"])
    t = best["terms"]
    print(
        f"\nbest F = {t['total']:.8g} = {t['representation_loss']:.6g} (‖XV−Z‖²) + {t['behavior_loss']:.6g} (‖XVU−Y‖²)"
        f" + {rep['lam1']}·{t['r_norm']:.6g} (‖V‖_R) + {rep['lam2']}·{t['a_norm']:.6g} (‖VU‖_A)"
    )
    print("\nmodality importance of the best fit (Fig. 6; each column sums to 1):")
    imp = best["modality_importance"]
    print(
        format_table(
            ["modality", "terrain", "behavior"],
            [[m, a, b] for m, a, b in zip(rep["modalities"], imp["terrain"], imp["behavior"])],
        )
    )


BASELINES = ("nochar", "lfd", "smal")


def _fit_baseline(ds, args: argparse.Namespace):
    """Fit a TRAL-paper baseline (the sweep's factory: default hyper-parameters, SMAL's λ = lam1)."""
    import time

    from ..sweep import METHODS, call_with_runs

    est = METHODS[args.method](args.lam1, args.lam2, args.seed, args.max_iter)
    t0 = time.perf_counter()
    call_with_runs(est.fit, ds.run_ids, ds.X, ds.Y, ds.terrain, ds.modality_sizes)
    rep = {"dataset": repr(ds), "method": args.method, "params": est.get_params(),
           "wall_time_s": time.perf_counter() - t0,
           "train_rmse": float(np.sqrt(np.mean((call_with_runs(est.predict, ds.run_ids, ds.X) - ds.Y) ** 2)))}
    if hasattr(est, "predict_terrain"):
        rep["train_terrain_accuracy"] = float(np.mean(call_with_runs(est.predict_terrain, ds.run_ids, ds.X)
                                                      == ds.terrain))
    return est, rep


def _cmd_fit(args: argparse.Namespace) -> int:
    ds = _load(args)
    if getattr(args, "method", "tral") != "tral":
        est, rep = _fit_baseline(ds, args)
        if args.save:
            from ..model_io import save_model

            classes = getattr(est, "classes_", None)
            rep["saved"] = {"path": str(save_model(
                est, args.save, modality_names=ds.modality_names, control_names=ds.control_names,
                terrain_names=None if classes is None else [ds.terrain_names[int(k)] for k in classes]))}
        if args.json:
            print(json.dumps(rep, indent=2))
        else:
            acc = rep.get("train_terrain_accuracy")
            print(f"{rep['dataset']}\n{args.method} {rep['params']}: train RMSE {rep['train_rmse']:.4g}"
                  + ("" if acc is None else f", train terrain accuracy {acc:.4f}") + f" ({rep['wall_time_s']:.2f} s)")
            if "saved" in rep:
                print(f"saved to {rep['saved']['path']}")
        return 0
    estimators: dict = {}
    rep = _fit_report(ds, args.lam1, args.lam2, args.solvers.split(","), args.max_iter, estimators)
    if not estimators:
        raise DataError(f"none of the solvers {args.solvers} could fit (see the report)")
    if getattr(args, "save", None):
        # The fit with the lowest F of Eq. (4) is the one worth keeping.
        best = min(estimators, key=lambda k: estimators[k].objective_)
        path = _save(estimators[best], ds, args.save)
        rep["saved"] = {"path": str(path), "solver": best}
    if args.json:
        print(json.dumps(rep, indent=2))
    else:
        _print_fit_report(rep)
        if "saved" in rep:
            print(f"\nsaved the {rep['saved']['solver']} fit to {rep['saved']['path']}")
    return 0


def model_certificate(est, ds) -> dict:
    """Partial-optimality certificate of a fitted TRAL on the data it was fitted on (docs/mathematics.md §7).

    The certificate is computed on Eq. (4) as the fit saw it (:meth:`TRAL.problem_arrays`,
    with the intercept treatment of docs/mathematics.md §10).
    """
    from ..verification import certify_partial

    X, Y, Z = est.problem_arrays(ds.X, ds.Y, ds.terrain)
    V, U, sizes = est.problem_solution()
    cert = certify_partial(V, U, X, Y, Z, sizes, est.lam1, est.lam2)
    return {"kind": "partial_optimality", "ok": cert.ok, "summary": cert.summary, "objective": cert.objective,
            "v_step_bound": cert.v_step.bound, "u_step_bound": cert.u_step.bound, "rtol": cert.v_step.rtol}


def _save(est, ds, path: str):
    """Save ``est`` with the dataset's names and its certificate."""
    from ..model_io import save_model

    return save_model(est, path, modality_names=ds.modality_names,
                      terrain_names=[ds.terrain_names[int(k)] for k in est.classes_],
                      control_names=ds.control_names, certificate=model_certificate(est, ds))


def data_args(p: argparse.ArgumentParser) -> None:
    """The dataset and λ options shared by ``demo``, ``fit`` and ``verify``."""
    p.add_argument("--data", help="a TerrainDataset .npz (default: a generated instance)")
    p.add_argument("--sim", action="store_true",
                   help="the default simulated dataset (5 terrains x 20 runs, 4000 samples; built and cached on "
                        "first use, a few minutes)")
    p.add_argument("--seed", type=int, default=0, help="seed of the generated instance")
    p.add_argument("--lam1", type=float, default=0.1, help="weight of the R-norm (Eq. 2)")
    p.add_argument("--lam2", type=float, default=0.1, help="weight of the A-norm (Eq. 5)")
    p.add_argument("--json", action="store_true", help="print JSON instead of tables")


_EXAMPLES = {
    "demo": "example:\n  convexterrain demo --solvers paper,mm --json",
    "fit": "examples:\n  convexterrain fit --data runs.npz --solvers mm --save model.npz\n"
           "  convexterrain fit --data runs.npz --method nochar --save nochar.npz\n"
           "  convexterrain fit --sim --lam1 0.1 --lam2 0.1 --solvers paper,mm,alternating --json",
}


def register(sub) -> None:
    for name, helptext in [
        ("demo", "fit TRAL on a generated instance with every solver and compare"),
        ("fit", "fit TRAL on a dataset with the chosen solvers and compare"),
    ]:
        p = sub.add_parser(name, help=helptext, description=helptext[0].upper() + helptext[1:] + ".",
                           epilog=_EXAMPLES[name])
        data_args(p)
        p.add_argument("--solvers", default="paper,mm,alternating,fast", help="comma-separated solver names")
        p.add_argument("--max-iter", type=int, default=500, help="iteration limit of each solver (default 500)")
        if name == "fit":
            p.add_argument("--method", choices=("tral", *BASELINES), default="tral",
                           help="tral (default), or a TRAL-paper baseline at its default hyper-parameters "
                                "(smal uses --lam1 as its Eq. 3 weight; --solvers does not apply)")
            p.add_argument("--save", metavar="MODEL",
                           help="write the fit (TRAL: the one with the lowest F) to MODEL (.npz; see "
                                "convexterrain.model_io)")
        p.set_defaults(func=_cmd_fit)
