import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import convexterrain as ct
from convexterrain.data.synthetic import make_tral_instance
from convexterrain.solvers import least_squares_init, solve
from convexterrain.solvers.paper import paper_u_update, paper_v_update
from convexterrain.tral import TRALProblem


def _problem(seed, lam1, lam2, n=80, sizes=(3, 4, 2, 3), c=3, r=2, centre=True):
    ds = make_tral_instance(n=n, modality_sizes=sizes, n_classes=c, n_controls=r, seed=seed)
    X, Y, Z = ds.X, ds.Y, ds.Z
    if centre:
        X, Y, Z = X - X.mean(0), Y - Y.mean(0), Z - Z.mean(0)
    return TRALProblem.from_arrays(X, Y, Z, sizes, lam1, lam2)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 10_000),
    lam1=st.sampled_from([0.0, 0.1, 1.0, 10.0, 100.0]),
    lam2=st.sampled_from([0.0, 0.1, 1.0, 10.0, 100.0]),
    centre=st.booleans(),
    linear_solver=st.sampled_from(["dense", "pcg"]),
)
def test_mm_never_increases_f(seed, lam1, lam2, centre, linear_solver):
    p = _problem(seed, lam1, lam2, centre=centre)
    res = solve(p, "mm", max_iter=60, tol=0.0, linear_solver=linear_solver)
    h = np.asarray(res.history)
    # Rounding, plus the smoothing bound ε (λ1 c m + λ2 m) of the module docstring.
    slack = 1e-12 * np.abs(h[:-1]) + res.guards["eps"] * (lam1 * 3 * 4 + lam2 * 4)
    assert np.all(h[1:] <= h[:-1] + slack), np.max(h[1:] - h[:-1])


@pytest.mark.parametrize("lams", [(0.1, 0.1), (5.0, 5.0)])
def test_alternating_never_increases_f(lams):
    p = _problem(3, *lams)
    res = solve(p, "alternating", max_iter=15, tol=0.0)
    h = np.asarray(res.history)
    assert np.all(h[1:] <= h[:-1] + 1e-7 * np.abs(h[:-1]))  # exact steps, to Clarabel's tolerance


def test_result_records_everything():
    p = _problem(0, 0.1, 0.1)
    res = solve(p, "mm", max_iter=7, tol=0.0, keep_iterates=True)
    assert res.n_iter == 7 and len(res.history) == 8 and len(res.times) == 7 and len(res.iterates) == 7
    assert res.status == "max_iter" and not res.converged
    assert res.guards == {"eps": 1e-8, "linear_solver": "auto", "ridge": 0.0, "psd_rcond": 1e-12,
                          "memory_budget": 2 * 2**30}
    assert res.objective == res.history[-1] == pytest.approx(p.objective(res.V, res.U))
    V0, U0 = least_squares_init(p)
    assert res.history[0] == pytest.approx(p.objective(V0, U0))
    res = solve(p, "mm", tol=1e-6)
    assert res.converged and res.status == "converged"


def test_time_limit_stops():
    p = _problem(0, 1.0, 1.0, n=300, sizes=(20,) * 6)
    res = solve(p, "mm", max_iter=10_000, tol=0.0, time_limit=0.05)
    assert res.status == "time_limit" and res.n_iter < 10_000


def test_paper_updates_match_printed_formulas_by_hand():
    # d = 2 (modalities (1, 1)), c = 2, r = 1, n = 3: every matrix small enough to write out.
    X = np.array([[1.0, 0.0], [0.0, 2.0], [1.0, 1.0]])
    Z = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 0.0]])
    Y = np.array([[1.0], [2.0], [0.0]])
    V = np.array([[1.0, -1.0], [0.5, 1.0]])
    U = np.array([[2.0], [1.0]])
    lam1, lam2 = 0.4, 0.6
    p = TRALProblem.from_arrays(X, Y, Z, (1, 1), lam1, lam2)
    G = np.array([[2.0, 1.0], [1.0, 5.0]])  # XᵀX
    XtZ = np.array([[2.0, 0.0], [1.0, 2.0]])  # XᵀZ
    # Step 4: D_i = diag(1/(2|v_i^1|), 1/(2|v_i^2|)); step 5: D̂ = diag(1/(2‖V^j U‖)),
    # |v_0| = (1, 0.5), |v_1| = (1, 1); V^1 U = 1·2 − 1·1 = 1, V^2 U = 0.5·2 + 1·1 = 2.
    d_hat = np.array([1 / (2 * 1.0), 1 / (2 * 2.0)])
    v0 = np.linalg.solve(G + lam1 * np.diag([1 / 2, 1 / 1]) + lam2 * np.diag(d_hat), XtZ[:, 0])
    v1 = np.linalg.solve(G + lam1 * np.diag([1 / 2, 1 / 2]) + lam2 * np.diag(d_hat), XtZ[:, 1])
    V_new = paper_v_update(p, V, U, eps=0.0)
    np.testing.assert_allclose(V_new, np.column_stack([v0, v1]), rtol=1e-9, atol=1e-12)
    # Step 8 / Eq. (10) with the consistent reading VᵀXᵀy: U = (VᵀGV + λ2 VᵀV)⁻¹ VᵀXᵀY.
    XtY = np.array([[1.0], [4.0]])
    U_exp = np.linalg.solve(V_new.T @ G @ V_new + lam2 * V_new.T @ V_new, V_new.T @ XtY)
    np.testing.assert_allclose(paper_u_update(p, V_new), U_exp, rtol=1e-9)


def test_paper_ignores_the_behaviour_loss():
    # Eq. (8) has no Y in it: with λ = 0, V never moves from the least-squares start,
    # whatever Y is (docs/mathematics.md §4). A correct V-step would change V with Y.
    p = _problem(1, 0.0, 0.0)
    res = solve(p, "paper", max_iter=5, tol=0.0)
    V0, _ = least_squares_init(p)
    np.testing.assert_allclose(res.V, V0, atol=1e-10)
    mm = solve(p, "mm", max_iter=5, tol=0.0)
    assert np.linalg.norm(mm.V - V0) > 1e-3
    assert mm.objective < res.objective


def test_paper_increases_f_on_informative_instance():
    p = _problem(2, 10.0, 10.0, n=200, sizes=(6,) * 6)
    res = solve(p, "paper", max_iter=50, tol=0.0)
    assert len(res.increases()) > 0  # the printed algorithm is not a descent method
    assert solve(p, "mm").objective < min(res.history)


def test_fast_returns_a_certified_result():
    res = solve(_problem(0, 0.1, 0.1), "fast", max_iter=20)
    assert res.solver == "fast" and set(res.certificate) >= {"v_step_gap", "u_step_gap", "rtol"}
    cert = res.certificate
    assert res.converged == (max(cert["relative_v_step_gap"], cert["relative_u_step_gap"]) <= 1e-6)


@pytest.mark.parametrize(
    "bad, match", [({"tol": -1}, "tol"), ({"max_iter": -2}, "max_iter"), ({"time_limit": 0}, "time_limit")]
)
def test_bad_options(bad, match):
    with pytest.raises(ct.DataError, match=match):
        solve(_problem(0, 0.1, 0.1), "mm", **bad)


def test_bad_start_named():
    with pytest.raises(ct.DataError, match="V must have shape"):
        solve(_problem(0, 0.1, 0.1), "mm", V0=np.zeros((2, 2)), U0=np.zeros((3, 2)))


@pytest.mark.parametrize("lams", [(0.0, 0.0), (0.1, 0.1), (10.0, 10.0), (100.0, 0.0), (0.0, 100.0)])
@pytest.mark.parametrize("centre", [False, True])
def test_mm_pcg_v_step_solves_the_same_system_as_dense(lams, centre):
    from convexterrain.solvers.mm import mm_v_update

    p = _problem(4, *lams, n=150, sizes=(5, 7, 3, 6), c=4, r=2, centre=centre)
    start = solve(p, "mm", max_iter=3, tol=0.0)
    Vd = mm_v_update(p, start.V, start.U, 1e-8, "dense")
    Vp = mm_v_update(p, start.V, start.U, 1e-8, "pcg")
    assert np.linalg.norm(Vp - Vd) <= 1e-6 * np.linalg.norm(Vd)
    assert p.objective(Vp, start.U) == pytest.approx(p.objective(Vd, start.U), rel=1e-10)


def test_mm_guards_report_pcg_and_bad_linear_solver():
    p = _problem(0, 0.1, 0.1)
    res = solve(p, "mm", max_iter=2, linear_solver="pcg")
    assert res.guards["linear_solver"] == "pcg" and res.guards["pcg_rtol"] > 0
    with pytest.raises(ValueError, match="linear_solver"):
        solve(p, "mm", linear_solver="lu")
