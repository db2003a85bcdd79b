"""``convexterrain verify``: the verification suite on a dataset."""

from __future__ import annotations

import argparse
import json

from .fit import _load, data_args

# convexterrain.tral.intercept.INTERCEPT_MODES, spelled out so that the CLI starts without
# importing the model (and cvxpy).
_INTERCEPT_MODES = ("bias", "centre", "none")


def _cmd_verify(args: argparse.Namespace) -> int:
    from .. import verification
    from ..tral.intercept import BIAS_NAME, intercept_data

    ds = _load(args)
    if args.model:
        return _verify_model(args, ds)
    # The problem the estimator solves by default: a constant feature as its own modality (§10).
    X, Y, Z, sizes = intercept_data(ds.X, ds.Y, ds.Z, ds.modality_sizes, args.intercept)
    names = [*ds.modality_names, BIAS_NAME] if args.intercept == "bias" else list(ds.modality_names)
    report = verification.run_suite(X, Y, Z, sizes, lam1=args.lam1, lam2=args.lam2, names=names,
                                    time_budget=args.time_budget, warm_start=() if args.cold else ("alternating",))
    report.params["intercept"] = args.intercept
    if args.json:
        print(json.dumps(report.to_dict(), indent=2))
    else:
        print(report.table())
    return 0 if report.ok else 1


def _verify_model(args: argparse.Namespace, ds) -> int:
    """Certify a saved model on the dataset it was fitted on: is each block optimal given the other?"""
    from ..model_io import load_model
    from .fit import model_certificate
    from .predict import check_columns

    model = load_model(args.model)
    check_columns(model, ds)
    cert = model_certificate(model.estimator, ds)
    print(json.dumps(cert, indent=2) if args.json else f"{args.model}: {cert['summary']}")
    return 0 if cert["ok"] else 1


def register(sub) -> None:
    p = sub.add_parser("verify", help="run the verification suite (certificates, decrease, convexity)",
                       description="Run the verification suite on a dataset: optimality certificates, objective "
                                   "decrease,\ncross-solver agreement and convexity probes. Exit code 1 when a "
                                   "check fails.",
                       epilog="examples:\n  convexterrain verify --data runs.npz\n  convexterrain verify --json\n"
                              "  convexterrain verify --model model.npz --data runs.npz   (certify a saved fit)")
    data_args(p)
    p.add_argument("--model", help="instead of the suite, certify this saved model on --data (its training data)")
    p.add_argument("--intercept", choices=_INTERCEPT_MODES, default="bias",
                   help="intercept treatment of Eq. (4) (default bias: a constant feature, as TRAL's default; "
                        "centre: the centred form of docs/mathematics.md §9; none: the data as given)")
    p.add_argument("--time-budget", type=float, default=22.0,
                   help="seconds shared by the solver calls (default 22); a solver stopped by it is INCOMPLETE, not "
                        "FAIL, and the last line says if the calls took longer")
    p.add_argument("--cold", action="store_true",
                   help="start every solver from Algorithm 1's start; by default the conic alternation starts from "
                        "the best earlier solver's final point (cold, it needs about 65 s on the default problem)")
    p.set_defaults(func=_cmd_verify)
