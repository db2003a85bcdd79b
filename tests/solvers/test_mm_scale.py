"""``mm`` at scale (issue 9, deliverable 2): no dense d·c system above the switch, and the
certificate stop (``stopping="certificate"``) checked against the verification suite."""

import numpy as np
import pytest
import scipy.linalg

import convexterrain as ct
from convexterrain.data.synthetic import make_tral_instance
from convexterrain.solvers import MM, solve
from convexterrain.solvers import mm as mm_module
from convexterrain.tral import TRALProblem
from convexterrain.verification import certify_u_step, certify_v_step
from convexterrain.verification.budget import SolverBudget
from convexterrain.verification.crosscheck import crosscheck_v_step

LIMIT = mm_module.DENSE_MAX_UNKNOWNS


@pytest.fixture
def no_dense_above_limit(monkeypatch):
    """Every dense factorisation, solve and Kronecker product in numpy / scipy refuses a square
    matrix larger than the switch; with d < LIMIT < d·c only a d·c system can be that large.
    Violations are also recorded, in case a caller catches the exception."""
    seen: list[str] = []

    def guard(name, fn, *which):
        def wrapped(*args, **kwargs):
            mats = [args[i] for i in which if i < len(args)]
            for m in mats:
                shape = np.shape(m)
                if len(shape) == 2 and min(shape) > LIMIT:
                    seen.append(f"{name}{shape}")
                    raise AssertionError(f"dense {name} of a {shape} matrix above DENSE_MAX_UNKNOWNS = {LIMIT}")
            out = fn(*args, **kwargs)
            if name == "kron" and np.ndim(out) == 2 and min(np.shape(out)) > LIMIT:
                seen.append(f"kron -> {np.shape(out)}")
                raise AssertionError(f"np.kron built a {np.shape(out)} matrix above DENSE_MAX_UNKNOWNS = {LIMIT}")
            return out
        return wrapped

    for mod, name in ((np.linalg, "eigh"), (np.linalg, "solve"), (np.linalg, "lstsq"), (np.linalg, "cholesky"),
                      (np.linalg, "pinv"), (np.linalg, "svd"), (scipy.linalg, "cho_factor"),
                      (scipy.linalg, "cholesky"), (scipy.linalg, "solve"), (scipy.linalg, "lu_factor")):
        monkeypatch.setattr(mod, name, guard(name, getattr(mod, name), 0))
    monkeypatch.setattr(np, "kron", guard("kron", np.kron))
    return seen


@pytest.fixture(scope="module")
def wide():
    """d = 240 < LIMIT < d·c = 1200, n = 150 < d (singular G), c = 5, r = 2."""
    ds = make_tral_instance(n=150, modality_sizes=(24,) * 10, n_classes=5, n_controls=2, n_informative=3, seed=3)
    return ds.X, ds.Y, ds.Z, ds.modality_sizes


def test_the_guard_catches_a_dense_v_step(wide, no_dense_above_limit):
    X, Y, Z, sizes = wide
    p = TRALProblem.from_arrays(X, Y, Z, sizes, 0.1, 0.1)
    with pytest.raises(AssertionError, match="above DENSE_MAX_UNKNOWNS"):
        mm_module.mm_v_update(p, np.ones((X.shape[1], 5)), np.ones((5, 2)), 1e-8, "dense")
    assert no_dense_above_limit


@pytest.mark.parametrize("lams", [(0.1, 0.1), (0.0, 0.1), (0.0, 0.0), (0.1, 0.0)])
def test_no_mm_path_builds_a_dense_system_above_the_switch(wide, no_dense_above_limit, lams):
    # λ1 = 0 with a singular G made a preconditioner block singular: that used to fall back
    # to the dense d·c solve, now the block's pseudo-inverse is used (one exact PCG step).
    X, Y, Z, sizes = wide
    lam1, lam2 = lams
    p = TRALProblem.from_arrays(X, Y, Z, sizes, lam1, lam2)
    res = solve(p, "mm", max_iter=4)
    assert np.all(np.isfinite(res.V)) and res.increases(1e-9) == []
    solve(p, "mm", max_iter=4, stopping="certificate", check_every=2)
    U = res.U if np.any(res.U) else np.ones((5, 2))
    ct.solve_v_step(X, Y, Z, U, sizes, lam1, lam2, solver="mm", tol=1e-3, max_iter=200)
    ct.solve_u_step(X, Y, res.V, sizes, lam2, solver="mm", tol=1e-3, max_iter=200)
    ct.representation_learning(X, Z, sizes, lam1, solver="mm", tol=1e-3, max_iter=200)
    crosscheck_v_step(p, U, ("mm",), budget=SolverBudget(2.0))  # the verification cross-check's mm
    assert no_dense_above_limit == []


def test_pcg_with_a_singular_block_reaches_the_surrogate_minimum(wide):
    # λ1 = 0, G singular: the rotated system is block diagonal and its blocks singular.
    X, Y, Z, sizes = wide
    p = TRALProblem.from_arrays(X, Y, Z, sizes, 0.0, 0.1)
    rng = np.random.default_rng(0)
    V, U = rng.standard_normal((X.shape[1], 5)), rng.standard_normal((5, 2))
    V_pcg = mm_module.mm_v_update(p, V, U, 1e-8, "pcg")
    V_dense = mm_module.mm_v_update(p, V, U, 1e-8, "dense")
    # Minimisers of the same singular quadratic may differ in its null space, never in F_U
    # or in XV, VU (what the surrogate sees); both decrease F from V.
    assert p.objective(V_pcg, U) == pytest.approx(p.objective(V_dense, U), rel=1e-9)
    np.testing.assert_allclose(X @ V_pcg, X @ V_dense, atol=1e-7 * np.abs(X @ V_dense).max())
    assert p.objective(V_pcg, U) < p.objective(V, U)


# ------------------------------------------------------------------ stopping="certificate"
@pytest.fixture(scope="module")
def inst():
    ds = make_tral_instance(n=300, modality_sizes=(6,) * 5, n_classes=3, n_controls=2, n_informative=2, seed=0)
    return ds.X, ds.Y, ds.Z, ds.modality_sizes


@pytest.mark.parametrize("lam", [0.5, 5.0])
def test_certificate_stop_is_what_the_verification_suite_certifies(inst, lam):
    X, Y, Z, sizes = inst
    p = TRALProblem.from_arrays(X, Y, Z, sizes, lam, lam)
    rtol = 1e-7
    res = solve(p, "mm", stopping="certificate", rtol=rtol, max_iter=5000)
    cert = res.certificate
    assert res.converged and res.status == "converged" and res.n_iter % 5 == 0  # checked every 5th iteration
    assert cert["rtol"] == rtol and cert["kind"] == "partial optimum (both block steps)"
    assert cert["relative_v_step_gap"] <= rtol and cert["relative_u_step_gap"] <= rtol
    # The suite's independent certificates agree: V optimal for U and U for V, to rtol.
    cv = certify_v_step(res.V, res.U, X, Y, Z, sizes, lam, lam, rtol=rtol)
    cu = certify_u_step(res.V, res.U, X, Y, sizes, lam, rtol=rtol)
    assert cv.ok and cu.ok
    # mm's gaps are sound: no exact block step from (V, U) gains more than its gap.
    V_best = ct.solve_v_step(X, Y, Z, res.U, sizes, lam, lam, solver="fast", rtol=1e-12)
    U_best = ct.solve_u_step(X, Y, res.V, sizes, lam, solver="fast", rtol=1e-12)
    slack = 1e-10 * abs(res.objective)
    assert res.objective - p.objective(V_best, res.U) <= cert["v_step_gap"] + slack
    assert res.objective - p.objective(res.V, U_best) <= cert["u_step_gap"] + slack


def test_certificate_of_an_unfinished_run_is_measured_at_its_last_point(inst):
    X, Y, Z, sizes = inst
    p = TRALProblem.from_arrays(X, Y, Z, sizes, 0.5, 0.5)
    res = solve(p, "mm", stopping="certificate", rtol=1e-10, max_iter=7, check_every=5)
    assert not res.converged and res.status == "max_iter" and res.n_iter == 7
    gap = res.certificate["v_step_gap"]
    assert gap > 1e-10 * abs(res.objective)
    # Measured at the returned (V, U), not at iteration 5: a fresh measurement agrees.
    fresh = MM(stopping="certificate")
    fresh.setup(p)
    assert fresh._measure_gaps(p, res.V, res.U)[0].gap == pytest.approx(gap, rel=1e-12)
    # The suite's bound is an upper bound on the same suboptimality; mm's gap cannot be below
    # what is left to gain by another V-step.
    V_next = ct.solve_v_step(X, Y, Z, res.U, sizes, 0.5, 0.5, solver="fast", rtol=1e-12)
    assert res.objective - p.objective(V_next, res.U) <= gap * (1 + 1e-9) + 1e-12


def test_default_stopping_is_unchanged(inst):
    # The reproductions depend on mm's default: its history is the plain alternation of the
    # two MM updates, stopped on the relative change of F, without a certificate.
    X, Y, Z, sizes = inst
    p = TRALProblem.from_arrays(X, Y, Z, sizes, 0.5, 0.5)
    res = solve(p, "mm", tol=1e-8)
    ref = solve(p, "mm", tol=1e-8, max_iter=1)  # the start point (Algorithm 1 steps 1-2) and one step
    assert ref.history == res.history[:2]
    V, U = ref.V, ref.U
    history = list(ref.history)
    while True:
        V = mm_module.mm_v_update(p, V, U, 1e-8)
        U = mm_module.mm_u_update(p, V, U, 1e-8)
        history.append(p.objective(V, U))
        if abs(history[-1] - history[-2]) <= 1e-8 * max(1.0, abs(history[-2])):
            break
    assert history == res.history and res.certificate == {}


@pytest.mark.parametrize(("opts", "match"), [({"stopping": "gap"}, "stopping"), ({"rtol": 0.0}, "rtol"),
                                             ({"check_every": 0}, "check_every"),
                                             ({"check_every": 2.5}, "check_every")])
def test_certificate_options_are_validated(opts, match):
    with pytest.raises(ValueError, match=match):
        MM(**opts)


def test_zero_screened_result_carries_its_certificate(inst):
    X, Y, Z, sizes = inst
    p = TRALProblem.from_arrays(X, Y, Z, sizes, 1e6, 1e6)
    res = solve(p, "mm", stopping="certificate")
    assert res.guards.get("zero_screening") and not np.any(res.V)
    assert res.certificate["relative_v_step_gap"] <= 1e-6
