"""Validate once, factorise once: one verification run checks X once and QR-factorises it once.

(``verification/count_work.py`` measures the same on the ``convexterrain verify`` default
instance: before issue 8, X was validated 14 times and QR-factorised 4 times per run.)
"""

from __future__ import annotations

import collections
import sys

import numpy as np

import convexterrain._validation as validation
from convexterrain import solvers
from convexterrain.verification import run_suite


def _count(monkeypatch) -> collections.Counter:
    counts: collections.Counter = collections.Counter()
    originals = {name: getattr(validation, name) for name in ("as_float_matrix", "check_magnitude")}

    def counting(name, fn):
        def wrapper(a, arg_name, *args, **kwargs):
            counts[f"{name}({arg_name})"] += 1
            return fn(a, arg_name, *args, **kwargs)
        return wrapper

    for mod in list(sys.modules.values()):
        if getattr(mod, "__name__", "").startswith("convexterrain"):
            for name, fn in originals.items():
                if getattr(mod, name, None) is fn:
                    monkeypatch.setattr(mod, name, counting(name, fn))
    qr = np.linalg.qr

    def counting_qr(a, *args, **kwargs):
        counts[f"qr{np.shape(a)}"] += 1
        return qr(a, *args, **kwargs)

    monkeypatch.setattr(np.linalg, "qr", counting_qr)
    return counts


def test_one_suite_run_validates_and_factorises_x_once(monkeypatch):
    rng = np.random.default_rng(0)
    X = rng.standard_normal((40, 6))
    labels = rng.integers(0, 3, 40)
    Y = rng.standard_normal((40, 2))
    counts = _count(monkeypatch)
    report = run_suite(X, Y, labels, (2, 4), 0.1, 0.1, solvers=("mm",), max_iter=20, time_budget=5.0,
                       progress=False)
    assert report.rows  # the run did its work: solver rows, certificates, Eq. (3), convexity
    assert counts["as_float_matrix(X)"] == 1 and counts["check_magnitude(X)"] == 1
    assert counts["qr(40, 6)"] == 1


def test_a_step_entry_point_validates_once(monkeypatch):
    rng = np.random.default_rng(1)
    X, Y = rng.standard_normal((30, 5)), rng.standard_normal((30, 2))
    V = rng.standard_normal((5, 3))
    counts = _count(monkeypatch)
    solvers.solve_u_step(X, Y, V, (2, 3), 0.1)
    solvers.representation_learning(X, rng.integers(0, 3, 30), (2, 3), 0.1)
    assert counts["as_float_matrix(X)"] == 2 and counts["as_float_matrix(V)"] == 1  # one per call
    assert counts["qr(30, 5)"] == 2
