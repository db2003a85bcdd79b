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

from ..errors import SolverError
from ..solvers import make_solver
from ..solvers.conic_solve import conic_not_applicable, time_limit_options
from ..solvers.steps import representation_on
from ..tral.existence import existence_certificate
from ..tral.problem import TRALProblem
from ..tral.stats import QR_MEMORY_BUDGET, LeastSquaresData, check_arrays
from .budget import SolverBudget
from .certificates import DEFAULT_RTOL, VStepCertifier
from .convexity import DENSE_LIMIT, convexity_probe_on
from .crosscheck import crosscheck_v_step, mm_v_step_from, run_solver, step_verdict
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
    budget: SolverBudget | None = None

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
        if self.budget is not None:
            lines.append(self.budget.summary())
        if self.verdict == "INCOMPLETE":
            lines.append("no check failed; not completed to the tolerance: "
                         + ", ".join(r.check for r in self.rows if r.role == "check" and r.verdict == "INCOMPLETE")
                         + " (each row says why)")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        return jsonable({
            "ok": self.ok, "verdict": self.verdict, "params": self.params, "runtime_seconds": self.runtime,
            "budget": self.budget.to_dict() if self.budget is not None else None,
            "checks": [{"check": r.check, "role": r.role, "verdict": r.verdict, "figures": r.figures,
                        "report": r.report.to_dict() if r.report is not None else None} for r in self.rows],
        })


#: Arrays of the size of X that the measured V-step certificate holds at once (the SVD of X, its
#: error-free slices and the residual, :meth:`~.quadratic.Spectral.measure`).
_MEASURED_COPIES = 12


def v_step_certifier(problem: TRALProblem, X: np.ndarray, Y: np.ndarray, Z: np.ndarray) -> VStepCertifier:
    """The suite's V-step certifier: on X itself with the backward error measured when that fits
    in the thin QR's memory budget, else on the compressed data with the modelled one.

    On rank-deficient features the modelled backward error (8·max(n, d)·u·‖X‖₂ for the QR and
    the SVD) divided by the weakest curved direction was the largest term of the V-step bound
    (docs/mathematics.md §7); measured on X it is 70 times smaller on the simulated dataset.
    """
    if _MEASURED_COPIES * X.size * 8 <= QR_MEMORY_BUDGET:
        raw = LeastSquaresData.raw(X, Y, Z, validated=True)
        return VStepCertifier(raw, problem.modality_sizes, problem.lam1, problem.lam2, measured=True)
    return VStepCertifier(problem.data, problem.modality_sizes, problem.lam1, problem.lam2)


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
    solvers: Sequence[str] = ("paper", "fast", "mm", "alternating"),
    *,
    names: Sequence[str] | None = None,
    rtol: float = DEFAULT_RTOL,
    tol: float = 1e-10,
    max_iter: int = 2000,
    time_budget: float = 22.0,
    step_solvers: Sequence[str] | None = None,
    warm_start: Sequence[str] = ("alternating",),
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
    time_budget : seconds shared by every solver call (:class:`~.budget.SolverBudget`); a solver
        stopped by it is reported INCOMPLETE, not FAIL, and the table's last line says whether
        (and where) the calls took longer than the budget.
    step_solvers : solvers of the V-step cross-check (default clarabel and mm, plus SCS when
        d·c ≤ 1000 and OSQP when λ1 = λ2 = 0).
    warm_start : solver classes (by registry name) that start from the final point of the
        earlier solver with the lowest F instead of Algorithm 1's start. By default the conic
        alternation: each of its iterations is two interior-point solves (0.3 s on the default
        problem, a minute at d·c = 2810), and from Algorithm 1's start it needs about 100 of them,
        more than the whole default budget. Its certificate is unchanged (it certifies the point
        it is given, however it was reached); what a warm start gives up is the independence of
        its F from the earlier solver's, so warm-started solvers are left out of
        ``agreement[full problem]`` and labelled in the table. ``()``: every solver starts cold.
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
              "max_iter": max_iter, "time_budget": time_budget, "warm_start": list(warm_start)}
    rows: list[SuiteRow] = []
    cert = v_step_certifier(problem, Xm, Ym, Zm)
    params["v_step_backward_error"] = "measured on X" if cert.data.form == "raw" else "model (thin QR and SVD)"
    results = {}
    budget = SolverBudget(time_budget)
    warm_from: dict[str, str] = {}  # solver -> the solver whose final point it started from
    for k, spec in enumerate(solvers):
        # One share is held back for the convex-step solves after the loop.
        per_solver = budget.share(len(solvers) - k + 1)
        start, note = (None, None), ""
        if results and make_solver(spec).name in warm_start:
            src = min(results, key=lambda key: results[key].objective)
            start, note = (results[src].V, results[src].U), f" (warm-started from {src}'s final point)"
            warm_from[spec] = src
        say(f"solving with {spec}{note} (time limit {per_solver:.0f} s)")
        t0 = time.perf_counter()
        status, res = run_solver(problem, spec, tol=tol, max_iter=max_iter, time_limit=per_solver, start=start)
        budget.charge(spec, per_solver, time.perf_counter() - t0)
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
                f"{res.n_iter} it, {res.wall_time:.2f} s{note}")
        certified, proven_not = part.ok, False
        if claims and rv.bound > rtol * abs(rv.objective) and np.isfinite(rv.objective):
            # The V-step bound of this point can be loose where X is rank-deficient (κ, docs/mathematics.md
            # §7) although the point is optimal. A second point of the same V-step, mm's V-update iterated
            # from this one, gives another certified lower bound L on min_V F(·, U), valid for this point
            # too: V is within F(V, U) − max(L, its own) of it. Conversely, if that point's F is lower
            # by more than the tolerance, this V is proven not to be a V-step optimum.
            share = budget.share(len(solvers) - k + 1)
            t0 = time.perf_counter()
            Vp, stopped = mm_v_step_from(problem, res.U, res.V, time_limit=share)
            budget.charge(f"V-step polish of {spec}", share, time.perf_counter() - t0)
            rp = cert.certify(Vp, res.U, rtol)
            gap = rv.objective - max(rv.lower_bound, rp.lower_bound)
            certified = ru.ok and gap <= rtol * abs(rv.objective)
            proven_not = rv.objective - rp.objective > rtol * abs(rv.objective)
            figs += (f"; mm's V-step from this V ({stopped}): F {fmt(rp.objective - rv.objective)} from it, lower "
                     f"bound {fmt(rp.lower_bound)}, so V|U within {fmt(gap)} (rel {fmt(gap / abs(rv.objective))})")
        if not claims:
            verdict = "PASS" if part.ok else "FINDING"
            role = "finding"
        elif certified:
            verdict, role = "PASS", "check"
        else:
            # Not certified is not proven wrong: FAIL only when the point is shown not to be a V-step
            # optimum (a lower F found at its U) by a solver that says it converged.
            verdict, role = ("FAIL" if proven_not and res.converged else "INCOMPLETE"), "check"
        rows.append(SuiteRow(f"partial_optimum[{spec}]", role, verdict, figs, part))
    if results:
        best = min(results, key=lambda k: results[k].objective)
        bres = results[best]
        # Agreement is a question about independent runs: a warm-started solver is listed, not counted.
        label = {k: f"{k} (from {warm_from[k]})" if k in warm_from else k for k in results}
        spread = ", ".join(f"{label[k]} {fmt(v.objective - bres.objective)}" for k, v in results.items())
        cold = [v.objective for k, v in results.items() if k not in warm_from]
        same = all(f - min(cold) <= rtol * max(1.0, abs(min(cold))) for f in cold)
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
        kkt_certified = any(row.check == f"partial_optimum[{best}]" and row.verdict == "PASS" and row.report.ok
                            for row in rows)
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
        steps = crosscheck_v_step(problem, bres.U, step_solvers, rtol, cert, budget=budget, reserve=1, V0=bres.V)
        step_v, step_why, _ = step_verdict(steps, rtol)
        step_figs = "; ".join(
            f"{s['solver']} {s['objective']:.10g} (bound {fmt(s['bound'])}, {s['seconds']:.2f} s"
            + (f", from {best}'s V, {s['stopped']}" if "stopped" in s else "") + ")"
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
        share = budget.share(1)
        t0 = time.perf_counter()
        try:
            Vr = representation_on(eq3, "clarabel", **time_limit_options("clarabel", share))
        finally:
            budget.charge("Eq. (3) clarabel", share, time.perf_counter() - t0)
        rep = VStepCertifier(eq3.data, eq3.modality_sizes, eq3.lam1, 0.0).certify(
            Vr, np.zeros((c, 1)), rtol, step="representation")
        rows.append(SuiteRow("certificate[eq3, clarabel]", "check", "PASS" if rep.ok else "FAIL",
                             f"F = {fmt(rep.objective)}, bound {fmt(rep.bound)} (rel {fmt(rep.relative_bound)})", rep))
    except SolverError as exc:
        # A solve stopped by its share of the budget is not a failure of the package.
        verdict = "INCOMPLETE" if exc.status == "time_limit" else "FAIL"
        rows.append(SuiteRow("certificate[eq3, clarabel]", "check", verdict, f"{type(exc).__name__}: {exc}"[:160]))
    except Exception as exc:  # any other failure is reported in the table, not raised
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
    return SuiteReport(rows=rows, params=params, runtime=runtime, budget=budget)
