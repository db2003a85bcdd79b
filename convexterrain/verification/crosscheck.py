"""Cross-solver agreement on one problem.

Two levels, because they mean different things:

* **Convex steps** (the V-step at a fixed U): every solver must reach the same optimal
  value, and each point must carry a certificate. Disagreement beyond the certified
  bounds is a failure of a solver or of the formulation.
* **Full problem** (Eq. 4, biconvex): solvers may stop at different partial optima, so
  different objective values are a *finding*, reported side by side with the distance
  between iterates and each final point's partial-optimality certificate.

Solvers are :class:`~convexterrain.solvers.base.Solver` objects or their shorthands
(``paper``, ``mm``, ``alternating`` = ``alternating[clarabel]``, ``alternating[scs]``,
``alternating[osqp]``, ``fast``; :func:`~convexterrain.solvers.make_solver`). A solver that
raises ``NotImplementedError`` is reported "not available"; one whose ``applies_to``
refuses the problem (OSQP on a cone program) "not applicable"; neither fails the check.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..errors import SolverError
from ..solvers import Solver, make_solver
from ..solvers.conic_solve import conic_not_applicable, solve_conic, time_limit_options
from ..solvers.mm import mm_v_update
from ..solvers.screening import v_step_is_zero
from ..solvers.steps import mm_v_step
from ..tral.conic import v_step_problem
from ..tral.problem import TRALProblem
from .budget import SolverBudget
from .certificates import DEFAULT_RTOL, VStepCertifier
from .partial import certify_partial_problem
from .reports import Report, fmt


def run_solver(problem: TRALProblem, spec: str | Solver, start: tuple = (None, None),
               **options: object) -> tuple[str, object]:
    """Run one solver (a shorthand or a :class:`~convexterrain.solvers.base.Solver`) from
    ``start = (V0, U0)`` (default Algorithm 1's start); return (status, SolverResult or message).
    Never raises for solver trouble.

    Whether the solver applies to ``problem`` is the solver's own capability (``applies_to``).
    """
    solver = make_solver(spec, **options)
    reason = solver.applies_to(problem)
    if reason is not None:
        return "not applicable", reason
    try:
        return "ok", solver.solve(problem, *start)
    except NotImplementedError as exc:
        return "not available", str(exc)
    except SolverError as exc:
        return "solver error", str(exc)


@dataclass
class CrossCheckReport(Report):
    """Side-by-side results of several solvers.

    Attributes
    ----------
    rows : one dict per solver (full problem): status, objective, n_iter, wall_time,
        converged, V/W distance to the best run, partial-optimality bounds.
    steps : one dict per step solver (V-step at the best U): value, certificate bound.
    """

    rows: list = field(default_factory=list)
    steps: list = field(default_factory=list)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300))


def mm_v_step_from(problem: TRALProblem, U: np.ndarray, V0: np.ndarray, *, tol: float = 1e-13, eps: float = 1e-10,
                   time_limit: float | None = None, max_iter: int = 20_000) -> tuple[np.ndarray, str]:
    """The MM V-update iterated from ``V0`` to a relative change of F ≤ ``tol``, or until ``time_limit``.

    Returns the last iterate and how it stopped. Unlike :func:`~convexterrain.solvers.steps.mm_v_step`
    it keeps the point a time limit stops it at: every point's certificate is a valid lower bound
    on the V-step's minimum, however far the point is from optimal.
    """
    if v_step_is_zero(problem, U):
        return np.zeros((problem.shape[0], U.shape[0])), "exact zero (screening)"
    V, f = V0, problem.objective(V0, U)
    t0 = time.perf_counter()
    for k in range(1, max_iter + 1):
        V_new = mm_v_update(problem, V, U, eps)
        f_new = problem.objective(V_new, U)
        done = abs(f - f_new) <= tol * max(1.0, abs(f))
        V, f = V_new, f_new
        if done:
            return V, f"converged after {k} updates"
        if time_limit is not None and time.perf_counter() - t0 > time_limit:
            return V, f"time limit after {k} updates"
    return V, f"max_iter after {max_iter} updates"


def crosscheck_v_step(problem: TRALProblem, U: np.ndarray, step_solvers: Sequence[str] = ("clarabel", "scs", "mm"),
                      rtol: float = DEFAULT_RTOL, certifier: VStepCertifier | None = None,
                      budget: SolverBudget | None = None, reserve: int = 0, V0: np.ndarray | None = None
                      ) -> list[dict]:
    """Solve the V-step at U with each solver; value, time and certificate of each.

    With a ``budget``, each solve is limited to an equal share of what is left of it (``reserve``
    more shares are kept for calls after these): the iterated MM V-update checks it after each
    update, the conic solvers through their own time-limit options. A run stopped by it is
    reported with status "time limit" and is not a disagreement. With ``V0`` (the V of the run
    that gave U), ``mm`` iterates from it (:func:`mm_v_step_from`) instead of from least squares,
    and keeps where its share stops it; the conic solvers always start from scratch.
    """
    cert = certifier or VStepCertifier(problem.data, problem.modality_sizes, problem.lam1, problem.lam2)
    out = []
    for k, name in enumerate(step_solvers):
        reason = None if name == "mm" else conic_not_applicable(name, problem.lam1, problem.lam2)
        if reason is not None:
            out.append({"solver": name, "status": "not applicable", "message": reason})
            continue
        share = None if budget is None else budget.share(len(step_solvers) - k + reserve)
        t0 = time.perf_counter()
        stopped = ""
        try:
            if name == "mm" and V0 is not None:
                V, stopped = mm_v_step_from(problem, U, V0, time_limit=share)
            elif name == "mm":
                V = mm_v_step(problem, U, time_limit=share)
            else:
                step = v_step_problem(problem.data, problem.modality_sizes, problem.lam1, problem.lam2, U)
                V = solve_conic(step, name, **time_limit_options(name, share))
        except SolverError as exc:
            status = "time limit" if exc.status == "time_limit" else "solver error"
            out.append({"solver": name, "status": status, "message": str(exc), "seconds": time.perf_counter() - t0})
            continue
        finally:
            if budget is not None:
                budget.charge(f"V-step {name}", share, time.perf_counter() - t0)
        seconds = time.perf_counter() - t0
        rep = cert.certify(V, U, rtol)
        out.append({"solver": name, "status": "ok", "objective": rep.objective, "bound": rep.bound,
                    "relative_bound": rep.relative_bound, "certified": rep.ok, "seconds": seconds,
                    "terms": rep.terms, "V": V, **({"stopped": stopped} if stopped else {})})
    return out


#: Relative slack for comparing a certified lower bound with an attained value: the rounding of
#: two evaluations of F, not an allowance of the certificates (they carry their own).
_EVAL_RTOL = 1e-12
_TERM_NAMES = {"perturbation": "data-perturbation allowance", "kappa": "payment for the dual weight on flat directions",
               "curved": "excess along curved directions", "flat": "decrease along flat directions",
               "penalty_gap": "penalty gap"}


def step_verdict(steps: Sequence[dict], rtol: float = DEFAULT_RTOL) -> tuple[str, str, float]:
    """Verdict of the V-step cross-check: PASS, FAIL or INCOMPLETE, a one-line reason, and L*.

    Every certificate gives a lower bound F_i − bound_i on the same minimum, so the best of
    them, L*, holds for every point: solver i's point is within F_i − L* of the optimum.

    * FAIL — some lower bound is above a value another solver attained (beyond the rounding
      of two evaluations of F): a certificate is violated, or a solver's objective is wrong.
    * PASS — no violation, and every solved point is within ``rtol · |F_i|`` of L* (a point kept
      from a run that its time limit stopped, ``stopped``, contributes its lower bound only).
    * INCOMPLETE — no violation, but some point is not certified to ``rtol``: the reason
      says whether that solver is *proven* inaccurate (its value is more than the tolerance
      above another's) or the certificates are too loose to decide (naming the largest term
      of the best bound), or that no step solver finished.
    """
    solved = [s for s in steps if s["status"] == "ok"]
    if not solved:
        why = "; ".join(f"{s['solver']} {s['status']}" for s in steps) or "no step solver"
        return "INCOMPLETE", f"no V-step solver finished ({why})", float("nan")
    vals = np.array([s["objective"] for s in solved])
    lows = np.array([s["objective"] - s["bound"] for s in solved])
    k_lo, k_min = int(np.argmax(lows)), int(np.argmin(vals))
    lo, f_min = float(lows[k_lo]), float(vals[k_min])
    if lo > f_min + _EVAL_RTOL * max(1.0, abs(f_min)):
        return "FAIL", (f"certificate violated: {solved[k_lo]['solver']}'s lower bound {lo:.10g} is above the value "
                        f"{f_min:.10g} attained by {solved[k_min]['solver']}"), lo
    late = []
    for s, f in zip(solved, vals):
        tol = rtol * abs(f)
        s["certified_gap"] = float(f - lo)
        # A run its time limit stopped did not finish: its lower bound counts (every certified lower
        # bound is valid), its point is not judged, as a run that returned nothing would not be.
        if f - lo > tol and not s.get("stopped", "").startswith(("time limit", "max_iter")):
            late.append((s, f))
    if not any(not s.get("stopped", "").startswith(("time limit", "max_iter")) for s in solved):
        return "INCOMPLETE", "no V-step solver finished (" + "; ".join(
            f"{s['solver']} {s.get('stopped') or s['status']}" for s in steps) + ")", lo
    if not late:
        return "PASS", "", lo
    s, f = max(late, key=lambda t: t[1] - lo)
    if f - f_min > rtol * abs(f):
        return "INCOMPLETE", (f"{s['solver']} inaccurate: its value is {f - f_min:.3g} ({(f - f_min) / abs(f):.2g} "
                              f"relative) above {solved[k_min]['solver']}'s, more than the tolerance {rtol:g}"), lo
    terms = next((t.get("terms") or {} for t in solved if t["objective"] - t["bound"] == lo), {})
    parts = {k: terms.get(k, 0.0) for k in _TERM_NAMES}
    big = max(parts, key=lambda k: parts[k]) if any(v > 0 for v in parts.values()) else ""
    detail = f"; largest term of that bound: {_TERM_NAMES[big]} {parts[big]:.3g}, docs/mathematics.md §7" if big else ""
    if len(solved) == 1:
        return "INCOMPLETE", (f"not certified to {rtol:g}: {s['solver']} is the only step solver that finished and "
                              f"its bound is {(f - lo) / abs(f):.2g} relative, so an inaccurate solver cannot be told "
                              f"from a loose certificate{detail}"), lo
    spread = (float(vals.max()) - f_min) / abs(f_min)
    return "INCOMPLETE", (f"not certified to {rtol:g}: the solvers agree to {spread:.2g} relative but the best "
                          f"certified lower bound is {(f - lo) / abs(f):.2g} relative below {s['solver']}'s value: "
                          f"the certificate is loose here, not (as far as the solvers show) a solver{detail}"), lo


def crosscheck_solvers(
    problem: TRALProblem,
    solvers: Sequence[str] = ("paper", "mm", "alternating[clarabel]", "alternating[scs]", "alternating[osqp]", "fast"),
    *,
    solver_options: dict[str, dict] | None = None,
    step_solvers: Sequence[str] = ("clarabel", "scs", "osqp", "mm"),
    rtol: float = DEFAULT_RTOL,
    progress: Callable[[str], None] | None = None,
    results: dict | None = None,
) -> CrossCheckReport:
    """Run ``solvers`` on ``problem`` and the step solvers on its V-step; compare.

    Parameters
    ----------
    solver_options : per solver name, keyword options (``tol``, ``max_iter``, ``time_limit``...).
    results : already computed ``SolverResult`` by solver name (not re-run).
    progress : called with a short message before each run (e.g. print to stderr).

    Returns
    -------
    CrossCheckReport
        ``ok`` iff :func:`step_verdict` is PASS: no certified lower bound is above an
        attained value, and every solved point is within the tolerance of the best lower
        bound. The full-problem rows are findings and never fail the check.
    """
    solver_options = solver_options or {}
    results = dict(results or {})
    cert = VStepCertifier(problem.data, problem.modality_sizes, problem.lam1, problem.lam2)
    runs: dict[str, tuple[str, object]] = {}
    for spec in solvers:
        if spec in results:
            runs[spec] = ("ok", results[spec])
            continue
        if progress:
            progress(f"crosscheck: running {spec}")
        runs[spec] = run_solver(problem, spec, **solver_options.get(spec, {}))
    done = {k: v for k, (s, v) in runs.items() if s == "ok"}
    best_name = min(done, key=lambda k: done[k].objective) if done else None
    rows = []
    for spec, (status, res) in runs.items():
        if status != "ok":
            rows.append({"solver": spec, "status": status, "message": str(res)[:200]})
            continue
        part = certify_partial_problem(problem, res.V, res.U, rtol, v_certifier=cert, label=spec)
        best = done[best_name]
        rows.append({
            "solver": spec, "status": "ok", "objective": res.objective, "n_iter": res.n_iter,
            "wall_time": res.wall_time, "converged": res.converged, "stop": res.status,
            "increases": len(res.increases()), "gap_to_best": res.objective - best.objective,
            "V_distance_to_best": _rel(res.V, best.V), "W_distance_to_best": _rel(res.V @ res.U, best.V @ best.U),
            "v_step_bound": part.v_step.bound, "u_step_bound": part.u_step.bound, "partial_optimum": part.ok,
        })
    steps = []
    if best_name is not None:
        if progress:
            progress(f"crosscheck: V-step at the U of {best_name} with {', '.join(step_solvers)}")
        steps = crosscheck_v_step(problem, done[best_name].U, step_solvers, rtol, cert)
    verdict, why, lo = step_verdict(steps, rtol)
    ok = verdict == "PASS"
    solved = [s for s in steps if s["status"] == "ok"]
    for s in solved:
        s["value_minus_best_lower_bound"] = float(s["objective"] - lo)
        s["V_distance_to_first"] = _rel(s["V"], solved[0]["V"])
    for s in steps:
        s.pop("V", None)
    full = ", ".join(f"{r['solver']}: {fmt(r['objective'])}" if r["status"] == "ok" else f"{r['solver']}: {r['status']}"
                     for r in rows)
    stp = ", ".join(f"{s['solver']}: {fmt(s['objective'])} (bound {fmt(s['bound'])})" if s["status"] == "ok"
                    else f"{s['solver']}: {s['status']}" for s in steps)
    summary = (f"full problem F: {full}. V-step at the best U: {stp}. "
               + ("step solvers agree, each certified" if ok else f"V-step check {verdict}: {why}"))
    return CrossCheckReport(name="crosscheck", ok=ok, summary=summary,
                            figures={"best": best_name, "solvers": rows, "v_step": steps, "rtol": rtol},
                            rows=rows, steps=steps)
