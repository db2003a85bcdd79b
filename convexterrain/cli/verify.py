"""``convexterrain verify``: the verification suite on a dataset."""

from __future__ import annotations

import argparse
import json

from .fit import _load, data_args


def _cmd_verify(args: argparse.Namespace) -> int:
    from .. import verification

    ds = _load(args)
    if args.model:
        return _verify_model(args, ds)
    report = verification.run_suite(ds.X, ds.Y, ds.Z, ds.modality_sizes, lam1=args.lam1, lam2=args.lam2)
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
    p.set_defaults(func=_cmd_verify)
