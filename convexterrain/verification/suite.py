"""``run_suite``: every check of the verification package on one problem, in one report.

This is what ``convexterrain verify`` prints. Each row is either a *check* (its failure
means the package is wrong: a monotone solver went up, a certified solver's point does
not certify, step solvers disagree) or a *finding* (a measured property of the paper's
claims: Algorithm 1 going up or stalling, F not being convex). Findings never make
``SuiteReport.ok`` false; they are the evidence the suite exists to print.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..solvers.conic_solve import conic_not_applicable
from ..solvers.steps import representation_on
from ..tral.existence import existence_certificate
from ..tral.problem import TRALProblem
from ..tral.stats import check_arrays
from .certificates import DEFAULT_RTOL, VStepCertifier
from .convexity import DENSE_LIMIT, convexity_probe_on
from .crosscheck import crosscheck_v_step, run_solver, step_verdict
from .decrease import decrease_facts, objective_decrease
from .kkt import kkt_v_step_from
from .partial import certify_partial_problem
from .reports import Report, fmt, jsonable


@dataclass
class SuiteRow:
    """One line of the suite table."""

    check: str
    role: str  # "check" or "finding"
    verdict: str  # PASS, FAIL, FINDING, INCOMPLETE, N/A
    figures: str
    report: Report | None = None


@dataclass
class SuiteReport:
    """All rows of a suite run, its parameters and its run time."""

    rows: list[SuiteRow] = field(default_factory=list)
    params: dict = field(default_factory=dict)
    runtime: float = 0.0

    @property
    def ok(self) -> bool:
        """True iff no *check* failed (findings and incomplete runs do not count)."""
        return not any(r.verdict == "FAIL" for r in self.rows)

    @property
    def verdict(self) -> str:
        """FAIL if a check failed, INCOMPLETE if none failed but some could not be completed, else PASS."""
        if not self.ok:
            return "FAIL"
        return "INCOMPLETE" if any(r.role == "check" and r.verdict == "INCOMPLETE" for r in self.rows) else "PASS"

    def table(self) -> str:
        """A plain-text terminal table: check, verdict, figures."""
        w1 = max([len("check")] + [len(r.check) for r in self.rows])
        w2 = max([len("verdict")] + [len(r.verdict) for r in self.rows])
        lines = [f"{'check':<{w1}}  {'verdict':<{w2}}  figures", f"{'-' * w1}  {'-' * w2}  {'-' * 7}"]
        lines += [f"{r.check:<{w1}}  {r.verdict:<{w2}}  {r.figures}" for r in self.rows]
        lines.append(f"overall: {self.verdict} ({sum(r.role == 'check' for r in self.rows)} checks, "
                     f"{sum(r.role == 'finding' for r in self.rows)} findings, {self.runtime:.1f} s)")
        if self.verdict == "INCOMPLETE":
            lines.append("no check failed; not completed to the tolerance: "
                         + ", ".join(r.check for r in self.rows if r.role == "check" and r.verdict == "INCOMPLETE")
                         + " (each row says why)")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        return jsonable({
            "ok": self.ok, "verdict": self.verdict, "params": self.params, "runtime_seconds": self.runtime,
            "checks": [{"check": r.check, "role": r.role, "verdict": r.verdict, "figures": r.figures,
                        "report": r.report.to_dict() if r.report is not None else None} for r in self.rows],
        })


class _Progress:
    def __init__(self, enabled: bool):
        self.enabled, self.t0 = enabled, time.perf_counter()

    def __call__(self, msg: str) -> None:
        if self.enabled:
            print(f"[verify {time.perf_counter() - self.t0:6.1f}s] {msg}", file=sys.stderr, flush=True)


def run_suite(
    X: object,
    Y: object,
    Z: object,
    modality_sizes: Sequence[int],
    lam1: float = 0.1,
    lam2: float = 0.1,
    solvers: Sequence[str] = ("paper", "mm", "alternating"),
    *,
    names: Sequence[str] | None = None,
    rtol: float = DEFAULT_RTOL,
    tol: float = 1e-10,
    max_iter: int = 2000,
    time_budget: float = 22.0,
    step_solvers: Sequence[str] | None = None,
    progress: bool = True,
) -> SuiteReport:
    """Run the verification suite on one TRAL problem.

    Parameters
    ----------
    X (n, d), Y (n, r) or (n,), Z (n, c) one-hot or (n,) labels, modality_sizes : the data.
    lam1, lam2 : weights of Eq. (4).
    solvers : solver names (``paper``, ``mm``, ``alternating``, ``alternating[scs]``, ``fast``...).
    names : modality names for the KKT table.
    rtol : tolerance of every certificate (bound ≤ rtol · max(1, |F|)).
    tol, max_iter : stopping rule passed to every solver.
    time_budget : seconds shared by the solvers (each gets an equal share of what the earlier
        ones left as its ``time_limit``); a solver stopped by it is reported INCOMPLETE, not FAIL.
    step_solvers : solvers of the V-step cross-check (default clarabel and mm, plus SCS when
        d·c ≤ 1000 and OSQP when λ1 = λ2 = 0).
    progress : print progress lines to stderr.

    Returns
    -------
    SuiteReport
    """
    say = _Progress(progress)
    t_start = time.perf_counter()
    # The one validation and the one factorisation of the run: every row below uses this problem.
    Xm, Ym, Zm = check_arrays(X, Y, Z, z_labels=True)
    problem = TRALProblem.from_arrays(Xm, Ym, Zm, modality_sizes, lam1, lam2, validated=True)
    d, c, r = problem.shape
    params = {"n": int(Xm.shape[0]), "d": d, "c": c, "r": r, "modality_sizes": list(problem.modality_sizes),
              "lam1": float(lam1), "lam2": float(lam2), "solvers": list(solvers), "rtol": rtol, "tol": tol,
              "max_iter": max_iter, "time_budget": time_budget}
    rows: list[SuiteRow] = []
    cert = VStepCertifier(problem.data, problem.modality_sizes, problem.lam1, problem.lam2)
    results = {}
    t_solvers = time.perf_counter()
    for k, spec in enumerate(solvers):
        # What the earlier solvers left of the budget is shared by the remaining ones.
        per_solver = max(1.0, (time_budget - (time.perf_counter() - t_solvers)) / (len(solvers) - k))
        say(f"solving with {spec} (time limit {per_solver:.0f} s)")
        status, res = run_solver(problem, spec, tol=tol, max_iter=max_iter, time_limit=per_solver)
        if status != "ok":
            rows.append(SuiteRow(f"solver[{spec}]", "finding", "N/A", f"{status}: {str(res)[:80]}"))
            continue
        results[spec] = res
        claims, decrease_rtol = decrease_facts(spec)  # the solver's own capabilities
        dec = objective_decrease(res, rtol=decrease_rtol, label=spec)
        nup = dec.figures["n_increases"]
        if claims:
            verdict = "PASS" if dec.ok else "FAIL"
        else:
            verdict = "PASS" if dec.ok else "FINDING"
        first = f"; first at t={dec.increases[0]['iteration']}" if nup else ""
        rows.append(SuiteRow(f"decrease[{spec}]", "check" if claims else "finding", verdict,
                             f"{nup} increases in {res.n_iter} iterations (tol {dec.rtol:g} rel; largest rel step up "
                             f"{fmt(dec.largest_relative)}){first}; F {fmt(res.history[0])} -> {fmt(res.objective)}",
                             dec))
        say(f"certifying the final point of {spec}")
        part = certify_partial_problem(problem, res.V, res.U, rtol, v_certifier=cert, label=spec)
        rv, ru = part.v_step, part.u_step
        figs = (f"F = {fmt(part.objective)}; V|U bound {fmt(rv.bound)} (rel {fmt(rv.relative_bound)}), "
                f"U|V bound {fmt(ru.bound)} (rel {fmt(ru.relative_bound)}); {res.status} after "
                f"{res.n_iter} it, {res.wall_time:.2f} s")
        if not claims:
            verdict = "PASS" if part.ok else "FINDING"
            role = "finding"
        elif not res.converged:
            verdict, role = ("PASS" if part.ok else "INCOMPLETE"), "check"
        else:
            verdict, role = ("PASS" if part.ok else "FAIL"), "check"
        rows.append(SuiteRow(f"partial_optimum[{spec}]", role, verdict, figs, part))
    if results:
        best = min(results, key=lambda k: results[k].objective)
        bres = results[best]
        spread = ", ".join(f"{k} {fmt(v.objective - bres.objective)}" for k, v in results.items())
        same = all(v.objective - bres.objective <= rtol * max(1.0, abs(bres.objective)) for v in results.values())
        rows.append(SuiteRow("agreement[full problem]", "finding", "PASS" if same else "FINDING",
                             f"best F = {fmt(bres.objective)} ({best}); F - best: {spread}", None))
        ex = existence_certificate(problem, bres.objective)
        rows.append(SuiteRow("minimiser_exists[F]", "finding", "PASS" if ex.minimiser_exists else "FINDING",
                             ex.summary(), Report("minimiser_exists[F]", ex.minimiser_exists, ex.summary(),
                                                  {"level": ex.level, "value": ex.value, "u_bound": ex.u_bound,
                                                   "sigma_lower": ex.sigma_lower})))
        say(f"KKT residuals per modality at the final point of {best}")
        kkt = kkt_v_step_from(cert, bres.V, bres.U, names)
        worst = max(kkt.modalities, key=lambda m: m["relative_displacement"])
        kkt_certified = any(row.check == f"partial_optimum[{best}]" and row.verdict == "PASS" for row in rows)
        rows.append(SuiteRow(f"kkt[v_step, {best}]", "check" if kkt_certified else "finding",
                             "PASS" if kkt.ok else ("FAIL" if kkt_certified else "FINDING"),
                             f"worst modality {worst['name']}: rel residual {fmt(worst['relative_residual'])}, "
                             f"rel Newton displacement {fmt(worst['relative_displacement'])} (tol {kkt.rtol:g}); "
                             "violating: "
                             f"{', '.join(kkt.violating) or 'none'}", kkt))
        if step_solvers is None:
            step_solvers = ["clarabel", "mm"] + (["scs"] if d * c <= 1000 else []) + (
                ["osqp"] if conic_not_applicable("osqp", problem.lam1, problem.lam2) is None else [])
        say(f"V-step cross-check at the U of {best}: {', '.join(step_solvers)}")
        steps = crosscheck_v_step(problem, bres.U, step_solvers, rtol, cert, mm_time_limit=max(2.0, time_budget / 4))
        step_v, step_why, _ = step_verdict(steps, rtol)
        step_figs = "; ".join(
            f"{s['solver']} {s['objective']:.10g} (bound {fmt(s['bound'])}, {s['seconds']:.2f} s)"
            if s["status"] == "ok" else f"{s['solver']} {s['status']}"
            for s in steps
        ) + (f" -- {step_why}" if step_why else "")
        rows.append(SuiteRow("crosscheck[v_step]", "check", step_v, step_figs,
                             Report("crosscheck[v_step]", step_v == "PASS", step_why or "V-step solvers agree, each "
                                    "certified", {"steps": steps, "verdict": step_v, "reason": step_why})))
    say("Eq. (3) with clarabel and its group-lasso certificate")
    try:
        # Eq. (3) is the V-step with Y = 0 and U = 0: the same factorisation without the controls.
        eq3 = TRALProblem(problem.data.without_controls(), problem.modality_sizes, problem.lam1, 0.0)
        Vr = representation_on(eq3, "clarabel")
        rep = VStepCertifier(eq3.data, eq3.modality_sizes, eq3.lam1, 0.0).certify(
            Vr, np.zeros((c, 1)), rtol, step="representation")
        rows.append(SuiteRow("certificate[eq3, clarabel]", "check", "PASS" if rep.ok else "FAIL",
                             f"F = {fmt(rep.objective)}, bound {fmt(rep.bound)} (rel {fmt(rep.relative_bound)})", rep))
    except Exception as exc:  # a solver failure is reported in the table, not raised
        rows.append(SuiteRow("certificate[eq3, clarabel]", "check", "FAIL", f"{type(exc).__name__}: {exc}"[:120]))
    say("convexity probe")
    # The final point is probed only when its Hessian is small enough to be formed exactly:
    # there the interesting number is an exact (usually positive) eigenvalue, and a loose
    # Lanczos estimate of a positive one would mean nothing.
    small = d * c + c * r <= DENSE_LIMIT
    pts = [(f"final point of {k}", v.V, v.U) for k, v in results.items() if decrease_facts(k)[0]][:1] if small else []
    conv = convexity_probe_on(problem, extra_points=pts)
    probes = "; ".join(f"{p['point']}: eig {fmt(p['eigenvalue'])}" for p in conv.probes)
    figs = (f"midpoint violation {fmt(conv.witness.get('violation', float('nan')))} at {conv.point} (t = "
            f"{fmt(conv.witness.get('t', float('nan')))}); {probes}") if conv.violated else f"none found; {probes}"
    rows.append(SuiteRow("convexity[F]", "finding", "FINDING" if conv.violated else "PASS", figs, conv))
    runtime = time.perf_counter() - t_start
    say(f"done in {runtime:.1f} s")
    return SuiteReport(rows=rows, params=params, runtime=runtime)
