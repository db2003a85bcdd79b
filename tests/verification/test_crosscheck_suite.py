"""Cross-solver agreement, the suite report, the convergence study and the scripts."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from convexterrain import verification as cv
from convexterrain.data.synthetic import make_tral_instance
from convexterrain.tral import TRALProblem
from convexterrain.verification.study import convergence_study, plot_from_csv, read_csv, write_csv

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def small_problem():
    ds = make_tral_instance(n=150, modality_sizes=(3, 4, 2), n_classes=3, n_controls=2, seed=11)
    return ds


def test_crosscheck_statuses_and_agreement(small_problem):
    ds = small_problem
    prob = TRALProblem.from_arrays(ds.X, ds.Y, ds.Z, ds.modality_sizes, 0.5, 0.5)
    opts = {s: {"tol": 1e-10, "max_iter": 1000} for s in ("mm", "alternating[clarabel]", "fast")}
    rep = cv.crosscheck_solvers(prob, ("paper", "mm", "alternating[clarabel]", "alternating[osqp]", "fast"),
                                solver_options=opts, step_solvers=("clarabel", "mm", "osqp"))
    status = {r["solver"]: r["status"] for r in rep.rows}
    assert status == {"paper": "ok", "mm": "ok", "alternating[clarabel]": "ok",
                      "alternating[osqp]": "not applicable", "fast": "ok"}
    assert rep.ok, rep.summary
    rows = {r["solver"]: r for r in rep.rows if r["status"] == "ok"}
    assert rows["mm"]["partial_optimum"] and rows["alternating[clarabel]"]["partial_optimum"]
    assert rows["fast"]["partial_optimum"]
    assert abs(rows["mm"]["objective"] - rows["alternating[clarabel]"]["objective"]) < 1e-6 * rows["mm"]["objective"]
    assert {s["solver"]: s["status"] for s in rep.steps}["osqp"] == "not applicable"
    json.dumps(rep.to_dict())


def test_crosscheck_osqp_applies_when_unpenalised(small_problem):
    ds = small_problem
    prob = TRALProblem.from_arrays(ds.X, ds.Y, ds.Z, ds.modality_sizes, 0.0, 0.0)
    rep = cv.crosscheck_solvers(prob, ("mm",), solver_options={"mm": {"tol": 1e-12}},
                                step_solvers=("clarabel", "osqp", "mm"))
    assert all(s["status"] == "ok" and s["certified"] for s in rep.steps), rep.summary


def test_run_suite_table_and_json(small_problem):
    ds = small_problem
    rep = cv.run_suite(ds.X, ds.Y[:, 0], ds.terrain, ds.modality_sizes, 10.0, 10.0, time_budget=20, progress=False,
                       names=ds.modality_names)
    assert rep.ok, rep.table()
    table = rep.table()
    for check in ("decrease[paper]", "decrease[mm]", "partial_optimum[alternating]", "kkt[v_step", "convexity[F]",
                  "crosscheck[v_step]", "certificate[eq3, clarabel]"):
        assert check in table
    verdicts = {r.check: r.verdict for r in rep.rows}
    assert verdicts["decrease[paper]"] == "FINDING"  # λ = 10: Algorithm 1 as printed increases F
    assert verdicts["decrease[mm]"] == "PASS" and verdicts["convexity[F]"] == "FINDING"
    d = rep.to_dict()
    json.dumps(d)
    assert d["ok"] is True and d["params"]["lam1"] == 10.0


def test_suite_fails_when_a_monotone_solver_increases(small_problem, monkeypatch):
    from convexterrain.verification import suite

    real = suite.run_solver

    def fake(problem, spec, **kw):
        status, res = real(problem, spec, **kw)
        if spec == "mm":
            res.history[2] = res.history[1] * 1.01  # a monotone solver that went up
        return status, res

    monkeypatch.setattr(suite, "run_solver", fake)
    ds = small_problem
    rep = cv.run_suite(ds.X, ds.Y, ds.Z, ds.modality_sizes, 1.0, 1.0, solvers=("mm",), time_budget=10,
                       progress=False)
    assert not rep.ok
    assert {r.check: r.verdict for r in rep.rows}["decrease[mm]"] == "FAIL"


def test_convergence_study_csv_and_png(small_problem, tmp_path):
    ds = small_problem
    probs = [("lam=10", TRALProblem.from_arrays(ds.X, ds.Y, ds.Z, ds.modality_sizes, 10.0, 10.0))]
    st = convergence_study(probs, ("paper", "mm"), max_iter=200, time_limit=10)
    csv_path = write_csv(st.rows, tmp_path / "c.csv")
    rows = read_csv(csv_path)
    assert {r["solver"] for r in rows} == {"paper", "mm"}
    assert min(r["gap"] for r in rows) >= -1e-9 * abs(st.references["lam=10"]["F_ref"])
    assert any(r["increase"] for r in rows if r["solver"] == "paper")
    assert not any(r["increase"] for r in rows if r["solver"] == "mm")
    assert st.references["lam=10"]["partial_optimality"]["ok"]
    png = plot_from_csv(csv_path, tmp_path / "c.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _load(script: str):
    spec = importlib.util.spec_from_file_location(f"_script_{script}", ROOT / "verification" / f"{script}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_scripts_on_a_small_dataset(small_problem, tmp_path):
    data = small_problem.save(tmp_path / "small.npz")
    out = tmp_path / "dec.json"
    code = _load("check_objective_decrease").main(["--data", str(data), "--out", str(out), "--grid", "10",
                                                    "--solvers", "paper,mm", "--quiet"])
    rep = json.loads(out.read_text())
    assert code == 0 and rep["ok"]
    paper = [r for r in rep["runs"] if r["solver"] == "paper"][0]
    assert paper["role"] == "finding" and paper["report"]["figures"]["n_increases"] > 0
    out = tmp_path / "conv.json"
    assert _load("check_convexity").main(["--data", str(data), "--out", str(out), "--quiet"]) == 0
    assert json.loads(out.read_text())["probe"]["figures"]["violated"] is True


def test_reports_are_json_safe():
    from convexterrain.verification.reports import jsonable

    assert jsonable({"a": np.float64("inf"), "b": np.arange(2), "c": (np.bool_(True),)}) == {
        "a": "inf", "b": [0, 1], "c": [True]}


def _step(solver, objective, bound, terms=None):
    return {"solver": solver, "status": "ok", "objective": objective, "bound": bound, "terms": terms or {}}


def test_step_verdict_fails_only_on_a_violated_certificate():
    # b's lower bound 10.5 is above the value 10.0 that a attained: b's certificate is wrong.
    verdict, why, lo = cv.crosscheck.step_verdict([_step("a", 10.0, 1e-3), _step("b", 11.0, 0.5)])
    assert verdict == "FAIL" and "violated" in why and "b" in why and lo == 10.5


def test_step_verdict_certifies_a_point_by_another_solvers_lower_bound():
    # a's own bound is loose (1e-2), but b's certificate puts the minimum above 10 − 1e-7.
    steps = [_step("a", 10.0 + 1e-7, 1e-2), _step("b", 10.0, 1e-7)]
    verdict, why, lo = cv.crosscheck.step_verdict(steps, rtol=1e-6)
    assert verdict == "PASS" and why == "" and lo == pytest.approx(10.0 - 1e-7)
    assert steps[0]["certified_gap"] == pytest.approx(2e-7)


def test_step_verdict_tells_an_inaccurate_solver_from_a_loose_certificate():
    inaccurate = [_step("a", 10.01, 0.02), _step("b", 10.0, 1e-7)]
    verdict, why, _ = cv.crosscheck.step_verdict(inaccurate, rtol=1e-6)
    assert verdict == "INCOMPLETE" and why.startswith("a inaccurate")
    loose = [_step("a", 10.0 + 1e-9, 1e-3, {"perturbation": 8e-4, "kappa": 2e-4}), _step("b", 10.0, 2e-3)]
    verdict, why, _ = cv.crosscheck.step_verdict(loose, rtol=1e-6)
    assert verdict == "INCOMPLETE" and "loose" in why and "data-perturbation" in why and "\n" not in why
    verdict, why, _ = cv.crosscheck.step_verdict(loose[:1], rtol=1e-6)
    assert verdict == "INCOMPLETE" and "only step solver" in why and "cannot be told" in why
    verdict, why, _ = cv.crosscheck.step_verdict([{"solver": "mm", "status": "time limit"}])
    assert verdict == "INCOMPLETE" and "mm time limit" in why


def test_suite_verdict_says_incomplete_and_which_checks():
    from convexterrain.verification.suite import SuiteReport, SuiteRow

    rows = [SuiteRow("a", "check", "PASS", ""), SuiteRow("b", "check", "INCOMPLETE", "why"),
            SuiteRow("c", "finding", "FINDING", "")]
    rep = SuiteReport(rows=rows)
    assert rep.ok and rep.verdict == "INCOMPLETE" and rep.to_dict()["verdict"] == "INCOMPLETE"
    assert "overall: INCOMPLETE" in rep.table() and "not completed to the tolerance: b " in rep.table()
    rep.rows.append(SuiteRow("d", "check", "FAIL", ""))
    assert not rep.ok and rep.verdict == "FAIL"
    assert SuiteReport(rows=rows[:1]).verdict == "PASS"


def test_budget_summary_says_by_how_much_and_where_it_was_exceeded():
    from convexterrain.verification.budget import SolverBudget

    b = SolverBudget(10.0)
    assert b.share(2) == 5.0
    b.charge("mm", 5.0, 4.0)
    assert b.share(1) == 6.0 and b.summary() == "solver time 4.0 s of a 10 s budget"
    b.charge("V-step clarabel", 6.0, 9.5)
    assert b.exceeded == 3.5 and b.share(1) == 1.0  # never below the minimum share
    assert "EXCEEDED by 3.5 s" in b.summary() and "V-step clarabel, 9.5 s against its share of 6.0 s" in b.summary()


def test_alternating_stops_inside_a_step_at_its_time_limit(small_problem):
    """Clarabel gets what is left of the solver's time limit; a step it stops ends the run at the last iterate."""
    from convexterrain.solvers import Alternating, alternating
    from convexterrain.solvers.init import resolve_start

    ds = small_problem
    prob = TRALProblem.from_arrays(ds.X, ds.Y, ds.Z, ds.modality_sizes, 0.5, 0.5)
    seen = []
    real = alternating.solve_conic

    def spy(step, conic, **options):  # record the limit handed to Clarabel, then let it run out of time
        seen.append(options.get("time_limit"))
        return real(step, conic, **{**options, "time_limit": 1e-9})

    alternating.solve_conic = spy
    try:
        res = Alternating(time_limit=30.0).solve(prob)
    finally:
        alternating.solve_conic = real
    V0, U0 = resolve_start(prob, None, None)
    assert res.status == "time_limit" and not res.converged and 0 < seen[0] <= 30.0
    assert np.array_equal(res.V, V0) and np.array_equal(res.U, U0)
    assert Alternating(tol=1e-10).solve(prob).converged  # without a limit the same run converges


def test_conic_time_limit_is_reported_as_such(small_problem):
    from convexterrain import SolverError
    from convexterrain.solvers.conic_solve import solve_conic, time_limit_options
    from convexterrain.tral.conic import v_step_problem

    ds = small_problem
    prob = TRALProblem.from_arrays(ds.X, ds.Y, ds.Z, ds.modality_sizes, 0.5, 0.5)
    step = v_step_problem(prob.data, prob.modality_sizes, 0.5, 0.5, np.ones((3, 2)))
    assert time_limit_options("scs", 2.0) == {"time_limit_secs": 2.0} and time_limit_options("clarabel", None) == {}
    with pytest.raises(SolverError) as err:
        solve_conic(step, "clarabel", **time_limit_options("clarabel", 1e-9))
    assert err.value.status == "time_limit"
    assert solve_conic(step, "clarabel", **time_limit_options("clarabel", 60.0)).shape == (prob.shape[0], 3)


def test_warm_started_solver_is_labelled_and_left_out_of_agreement(small_problem):
    ds = small_problem
    rep = cv.run_suite(ds.X, ds.Y, ds.Z, ds.modality_sizes, 1.0, 1.0, solvers=("mm", "alternating"), time_budget=20,
                       progress=False)
    rows = {r.check: r for r in rep.rows}
    assert "warm-started from mm's final point" in rows["partial_optimum[alternating]"].figures
    assert "alternating (from mm)" in rows["agreement[full problem]"].figures
    cold = cv.run_suite(ds.X, ds.Y, ds.Z, ds.modality_sizes, 1.0, 1.0, solvers=("mm", "alternating"), time_budget=20,
                        progress=False, warm_start=())
    assert "warm-started" not in cold.table() and cold.ok
    assert "solver time" in cold.table() and cold.to_dict()["budget"]["used"] > 0


def test_step_verdict_uses_a_stopped_run_for_its_lower_bound_only():
    stopped = {**_step("mm", 10.0 + 1e-3, 1e-3 + 1e-7), "stopped": "time limit after 25 updates"}
    # clarabel's own bound is loose; the stopped mm run's lower bound (10 − 1e-7) certifies it.
    verdict, why, lo = cv.crosscheck.step_verdict([_step("clarabel", 10.0, 1e-2), stopped], rtol=1e-6)
    assert verdict == "PASS" and lo == pytest.approx(10.0 - 1e-7)
    verdict, why, _ = cv.crosscheck.step_verdict([stopped], rtol=1e-6)
    assert verdict == "INCOMPLETE" and "no V-step solver finished" in why and "time limit after 25" in why


def test_partial_optimum_fails_only_when_a_lower_f_is_found_at_the_same_u(small_problem, monkeypatch):
    """A converged run whose V is not a V-step optimum: mm's V-step from that V finds a lower F, so FAIL.
    The same point from a run stopped by its time limit is INCOMPLETE; the unperturbed point PASSes."""
    from convexterrain.verification import suite

    real = suite.run_solver
    state = {"converged": True, "shift": 1e-2}

    def fake(problem, spec, **kw):
        status, res = real(problem, spec, **kw)
        res.V = res.V + state["shift"] * np.abs(res.V).max()  # moved off the V-step optimum
        res.objective = problem.objective(res.V, res.U)
        res.history[-1] = res.objective
        res.converged = state["converged"]
        return status, res

    monkeypatch.setattr(suite, "run_solver", fake)
    ds = small_problem
    run = lambda: {r.check: r for r in cv.run_suite(ds.X, ds.Y, ds.Z, ds.modality_sizes, 1.0, 1.0,  # noqa: E731
                                                      solvers=("mm",), time_budget=10, progress=False).rows}
    row = run()["partial_optimum[mm]"]
    assert row.verdict == "FAIL" and "mm's V-step from this V" in row.figures
    state["converged"] = False
    assert run()["partial_optimum[mm]"].verdict == "INCOMPLETE"
    state.update(converged=True, shift=0.0)
    assert run()["partial_optimum[mm]"].verdict == "PASS"
