"""Monotone-decrease reports and convexity probes (Theorem 1's claims; docs/mathematics.md §3)."""

from __future__ import annotations

import numpy as np
import pytest

from convexterrain import verification as cv
from convexterrain.data.synthetic import make_tral_instance
from convexterrain.solvers import solve
from convexterrain.tral import TRALProblem
from convexterrain.verification.convexity import hessian_vector, smallest_curvature


def test_hand_made_increasing_history():
    h = [10.0, 9.0, 9.5, 8.0, 8.0 + 1e-12, 7.0, 7.5]
    rep = cv.objective_decrease(h, rtol=1e-9)
    assert not rep.ok
    assert [x["iteration"] for x in rep.increases] == [2, 6]
    assert rep.increases[0]["absolute"] == pytest.approx(0.5)
    assert rep.increases[0]["relative"] == pytest.approx(0.5 / 9.0)
    assert rep.increases[1]["before"] == 7.0 and rep.increases[1]["after"] == 7.5
    assert "t=2" in rep.summary and "1e-09" in rep.summary


def test_decreasing_history_and_edge_cases():
    assert cv.objective_decrease([5.0, 4.0, 4.0, 1.0]).ok
    assert cv.objective_decrease([3.0]).ok
    assert not cv.objective_decrease([3.0, float("nan")]).ok
    # a rise below the stated tolerance is rounding, not an increase
    assert cv.objective_decrease([1e3, 1e3 * (1 + 1e-13)], rtol=1e-10).ok


def test_solver_histories():
    ds = make_tral_instance(n=300, seed=0)
    prob = TRALProblem.from_arrays(ds.X, ds.Y, ds.Z, ds.modality_sizes, 10.0, 10.0)
    paper = solve(prob, "paper", tol=1e-12, max_iter=200)
    rep = cv.objective_decrease(paper, rtol=1e-10)
    assert not rep.ok and len(rep.increases) >= 5  # Algorithm 1 as printed goes up
    assert [x["iteration"] for x in rep.increases] == paper.increases(rtol=1e-10)
    mm = solve(prob, "mm", tol=1e-12, max_iter=500)
    assert cv.objective_decrease(mm, rtol=1e-10).ok


def test_scalar_counterexample():
    rep = cv.scalar_counterexample()
    assert rep.violated
    w = rep.witness
    assert (w["F_plus"], w["F_minus"], w["F_mid"]) == pytest.approx((0.8125, 2.8125, 2.0))
    assert w["violation"] == pytest.approx(2.0 - 1.8125)
    assert rep.eigenvalue == pytest.approx(1 - np.sqrt(5))  # Hessian [[2, -2], [-2, 0]] at the origin


def test_probe_finds_violation_on_generated_instance():
    ds = make_tral_instance(n=200, modality_sizes=(4, 3, 5), seed=2)
    rep = cv.convexity_probe(ds.X, ds.Y, ds.terrain, ds.modality_sizes, 0.1, 0.1)
    assert rep.violated and rep.eigenvalue < 0
    w = rep.witness
    prob = TRALProblem.from_arrays(ds.X, ds.Y, ds.Z, ds.modality_sizes, 0.1, 0.1)
    # the witness is re-checkable from the stored points with the package's objective
    t, V, U, dV, dU = w["t"], w["V"], w["U"], w["dV"], w["dU"]
    lhs = prob.objective(V, U)
    rhs = 0.5 * (prob.objective(V - t * dV, U - t * dU) + prob.objective(V + t * dV, U + t * dU))
    assert lhs > rhs and lhs - rhs == pytest.approx(w["violation"])


def test_hessian_vector_matches_finite_differences():
    ds = make_tral_instance(n=80, modality_sizes=(3, 2), seed=4)
    prob = TRALProblem.from_arrays(ds.X, ds.Y, ds.Z, ds.modality_sizes, 0.0, 0.0)
    rng = np.random.default_rng(1)
    d, c, r = prob.shape
    V, U = rng.standard_normal((d, c)), rng.standard_normal((c, r))
    dV, dU = rng.standard_normal((d, c)), rng.standard_normal((c, r))
    h = 1e-4
    f = lambda s: prob.objective(V + s * dV, U + s * dU)  # noqa: E731
    second = (f(h) - 2 * f(0) + f(-h)) / h**2
    hV, hU = hessian_vector(prob, V, U, dV, dU)
    assert np.sum(hV * dV) + np.sum(hU * dU) == pytest.approx(second, rel=1e-5)
    lam, eV, eU = smallest_curvature(prob, V, U)
    hV, hU = hessian_vector(prob, V, U, eV, eU)
    assert np.sum(hV * eV) + np.sum(hU * eU) == pytest.approx(lam, rel=1e-8, abs=1e-8)


def test_lanczos_path_agrees_with_dense(monkeypatch):
    from convexterrain.verification import convexity

    ds = make_tral_instance(n=100, modality_sizes=(3, 3), seed=6)
    prob = TRALProblem.from_arrays(ds.X, ds.Y, ds.Z, ds.modality_sizes, 0.1, 0.1)
    d, c, r = prob.shape
    V, U = np.zeros((d, c)), np.zeros((c, r))
    dense = smallest_curvature(prob, V, U)[0]
    monkeypatch.setattr(convexity, "DENSE_LIMIT", 0)
    lanczos, dV, dU = smallest_curvature(prob, V, U)
    assert dense <= lanczos + 1e-9 * abs(dense)  # a Rayleigh quotient bounds λ_min from above
    assert lanczos == pytest.approx(dense, rel=1e-2)
    hV, hU = hessian_vector(prob, V, U, dV, dU)
    assert np.sum(hV * dV) + np.sum(hU * dU) == pytest.approx(lanczos, rel=1e-10)
