"""``convexterrain verify``: the verification suite on a dataset."""

from __future__ import annotations

import argparse
import json

from .fit import _load, data_args


def _cmd_verify(args: argparse.Namespace) -> int:
    from .. import verification

    ds = _load(args)
    report = verification.run_suite(ds.X, ds.Y, ds.Z, ds.modality_sizes, lam1=args.lam1, lam2=args.lam2)
    if args.json:
        print(json.dumps(report.to_dict(), indent=2))
    else:
        print(report.table())
    return 0 if report.ok else 1


def register(sub) -> None:
    p = sub.add_parser("verify", help="run the verification suite (certificates, decrease, convexity)",
                       description="Run the verification suite on a dataset: optimality certificates, objective "
                                   "decrease,\ncross-solver agreement and convexity probes. Exit code 1 when a "
                                   "check fails.",
                       epilog="examples:\n  convexterrain verify --data runs.npz\n  convexterrain verify --json")
    data_args(p)
    p.set_defaults(func=_cmd_verify)
