"""Count the validations and factorisations of one ``convexterrain verify`` run.

Issue 8 asks that the data be validated once, at the public entry point, and that its
statistics be computed once per verification run. This script measures it: it wraps the
package's validators and the QR / Cholesky / SVD routines with counters (only calls made
from ``convexterrain`` code count, not cvxpy's or scipy's own), runs the ``verify``
subcommand in-process, and prints how often each ran, with the shapes of the factorised
matrices.

Run from the repository root::

    PYTHONPATH=. python verification/count_work.py [--time-budget 22] [--json]

The solvers' per-iteration linear systems (the ``mm`` V-step's Cholesky, for instance)
are algorithm work, not repeated set-up: they are listed separately, by matrix shape, so
the data factorisations (X of shape (n, d), G of shape (d, d)) can be read off.
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import functools
import io
import json
import sys

import numpy as np
import scipy.linalg


def _caller_is_package(depth: int = 2) -> bool:
    return sys._getframe(depth).f_globals.get("__name__", "").startswith("convexterrain")


def install_counters() -> collections.Counter:
    """Wrap the validators and factorisations; return the counter they increment."""
    import convexterrain._validation as validation

    counts: collections.Counter = collections.Counter()

    def wrap_validator(fn, label):
        @functools.wraps(fn)
        def wrapper(a, name, *args, **kwargs):
            counts[f"{label}({name})"] += 1
            return fn(a, name, *args, **kwargs)
        return wrapper

    def wrap_factor(owner, attr, label):
        fn = getattr(owner, attr)

        @functools.wraps(fn)
        def wrapper(a, *args, **kwargs):
            if _caller_is_package():
                counts[f"{label}{tuple(np.shape(a))}"] += 1
            return fn(a, *args, **kwargs)
        setattr(owner, attr, wrapper)

    originals = {name: getattr(validation, name) for name in ("as_float_matrix", "check_magnitude")}
    wrapped = {name: wrap_validator(fn, name) for name, fn in originals.items()}
    validation.as_float_matrix = wrapped["as_float_matrix"]
    validation.check_magnitude = wrapped["check_magnitude"]
    # Modules that did ``from .._validation import as_float_matrix`` hold their own reference.
    import convexterrain.cli.verify  # noqa: F401  (import the whole verify path first)
    import convexterrain.verification  # noqa: F401
    for mod in list(sys.modules.values()):
        if getattr(mod, "__name__", "").startswith("convexterrain"):
            for name, fn in originals.items():
                if getattr(mod, name, None) is fn:
                    setattr(mod, name, wrapped[name])
    wrap_factor(np.linalg, "qr", "qr")
    wrap_factor(scipy.linalg, "qr", "qr")
    wrap_factor(np.linalg, "cholesky", "cholesky")
    wrap_factor(scipy.linalg, "cholesky", "cholesky")
    wrap_factor(scipy.linalg, "cho_factor", "cholesky")
    wrap_factor(np.linalg, "svd", "svd")
    wrap_factor(scipy.linalg, "svd", "svd")
    wrap_factor(np.linalg, "eigh", "eigh")
    return counts


def summarise(counts: collections.Counter, n: int, d: int) -> dict:
    """Totals: validations of X, QR of X, Cholesky of G (d × d), and everything by key."""
    x_like = f"({n}, {d})"
    return {
        "validations_of_X": sum(v for k, v in counts.items() if k.endswith("(X)")),
        "validations_total": sum(v for k, v in counts.items() if k.startswith(("as_float_matrix", "check_magnitude"))),
        "qr_of_X": sum(v for k, v in counts.items() if k == f"qr{x_like}"),
        "cholesky_of_G": sum(v for k, v in counts.items() if k == f"cholesky({d}, {d})"),
        "svd_total": sum(v for k, v in counts.items() if k.startswith("svd")),
        "by_call": dict(sorted(counts.items())),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--time-budget", type=float, default=22.0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    counts = install_counters()
    from convexterrain.cli import main as cli_main
    from convexterrain.cli.fit import _demo_dataset
    from convexterrain.tral.intercept import intercept_data

    ds = _demo_dataset(0)
    X = intercept_data(ds.X, ds.Y, ds.Z, ds.modality_sizes, "bias")[0]
    counts.clear()  # the dataset generation is not part of the run being measured
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        rc = cli_main(["verify", "--time-budget", str(args.time_budget)])
    summary = summarise(counts, *X.shape)
    summary["verify_exit_code"] = rc
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        for key, value in summary.items():
            if key != "by_call":
                print(f"{key:20s} {value}")
        print("by call:")
        for key, value in summary["by_call"].items():
            print(f"  {key:40s} {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
