"""Convergence study: objective gap versus iteration and wall time, for every solver.

After benchopt: the study is data first (one CSV row per solver iteration), and the
figure is drawn from the saved CSV, never from memory. The gap of iteration t is
F_t − F_ref, where F_ref is the best final F of any run on that problem, including a
reference ``mm`` run to a tight tolerance; the manifest records F_ref with the
partial-optimality certificate of the point that attains it (F is biconvex, so "best"
means the best partial optimum found, certified as such, not a certified global one).
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._io import atomic_write
from ..data.results import load_csv
from ..errors import DataError
from ..tral.problem import TRALProblem
from .certificates import DEFAULT_RTOL
from .crosscheck import run_solver
from .decrease import SOLVER_RTOL, family
from .partial import certify_partial_problem
from .reports import write_text_atomic

COLUMNS = ("problem", "lam1", "lam2", "solver", "iteration", "time", "objective", "gap", "increase")


@dataclass
class StudyResult:
    rows: list = field(default_factory=list)
    references: dict = field(default_factory=dict)  # problem label -> {F_ref, solver, certificate}
    runs: dict = field(default_factory=dict)  # problem label -> solver -> summary


def convergence_study(
    problems: Sequence[tuple[str, TRALProblem]],
    solvers: Sequence[str] = ("paper", "mm", "alternating"),
    *,
    tol: float = 1e-10,
    max_iter: int = 500,
    time_limit: float | None = 60.0,
    reference_tol: float = 1e-14,
    reference_max_iter: int = 20_000,
    rtol: float = DEFAULT_RTOL,
    progress: Callable[[str], None] | None = None,
) -> StudyResult:
    """Run every solver on every problem; one row per iteration (iteration 0 = the start)."""
    out = StudyResult()
    for label, problem in problems:
        results = {}
        for spec in solvers:
            if progress:
                progress(f"study {label}: {spec}")
            status, res = run_solver(problem, spec, tol=tol, max_iter=max_iter, time_limit=time_limit)
            if status == "ok":
                results[spec] = res
            else:
                out.runs.setdefault(label, {})[spec] = {"status": status, "message": str(res)[:200]}
        if progress:
            progress(f"study {label}: reference mm run (tol {reference_tol:g})")
        status, ref = run_solver(problem, "mm", tol=reference_tol, max_iter=reference_max_iter, time_limit=time_limit)
        finals = dict(results)
        if status == "ok":
            finals["reference (mm, tight)"] = ref
        best = min(finals, key=lambda k: finals[k].objective)
        F_ref = finals[best].objective
        part = certify_partial_problem(problem, finals[best].V, finals[best].U, rtol, label=best)
        out.references[label] = {"F_ref": F_ref, "attained_by": best, "partial_optimality": part.to_dict(),
                                 "lam1": problem.lam1, "lam2": problem.lam2}
        for spec, res in results.items():
            h = np.asarray(res.history)
            t = np.concatenate([[0.0], np.cumsum(res.times)])
            inc = set(res.increases(rtol=SOLVER_RTOL.get(family(spec), 1e-10)))
            for it, (f, tt) in enumerate(zip(h, t)):
                out.rows.append({"problem": label, "lam1": problem.lam1, "lam2": problem.lam2, "solver": spec,
                                 "iteration": it, "time": float(tt), "objective": float(f), "gap": float(f - F_ref),
                                 "increase": int(it in inc)})
            out.runs.setdefault(label, {})[spec] = {
                "status": res.status, "n_iter": res.n_iter, "final_objective": res.objective,
                "final_gap": res.objective - F_ref, "wall_time": res.wall_time, "n_increases": len(inc)}
    return out


def write_csv(rows: Sequence[dict], path: str | Path) -> Path:
    """The study rows as CSV (columns :data:`COLUMNS`), written atomically."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    w.writeheader()
    for row in rows:
        w.writerow({k: (repr(row[k]) if isinstance(row[k], float) else row[k]) for k in COLUMNS})
    return write_text_atomic(path, buf.getvalue())


def read_csv(path: str | Path) -> list[dict]:
    """The rows of a study CSV written by :func:`write_csv`, numbers parsed.

    Raises
    ------
    DataError
        Not a CSV table with the columns :data:`COLUMNS` (:func:`~convexterrain.data.results.load_csv`),
        or a value that is not what its column holds: a number for ``lam1, lam2, time,
        objective, gap`` (``nan``/``inf`` allowed, as written), a non-negative integer for
        ``iteration``, 0 or 1 for ``increase``; the message names the file, line and column.
    """
    rows = load_csv(path, require=COLUMNS)
    for line, r in enumerate(rows, start=2):
        try:
            for k in ("lam1", "lam2", "time", "objective", "gap"):
                r[k] = float(r[k])
            for k in ("iteration", "increase"):
                r[k] = int(r[k])
        except ValueError:
            raise DataError(f"{path}, line {line}: column {k} holds {r[k]!r}, not a number") from None
        if r["iteration"] < 0 or r["increase"] not in (0, 1):
            raise DataError(f"{path}, line {line}: iteration must be >= 0 and increase 0 or 1, got "
                            f"{r['iteration']}, {r['increase']}")
    return rows


def plot_from_csv(csv_path: str | Path, png_path: str | Path) -> Path:
    """Draw gap vs iteration (top) and vs wall time (bottom), one column per problem, from the CSV.

    Gaps are drawn on a log scale, floored at 1e-16·max(1, |F_ref|) (a gap of exactly 0 or
    a rounding-negative one cannot be drawn; the CSV keeps the raw value). Iterations at
    which F increased are marked with red crosses.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = read_csv(csv_path)
    if not rows:
        raise DataError(f"{csv_path}: no study rows to draw")
    problems = list(dict.fromkeys(r["problem"] for r in rows))
    fig, axes = plt.subplots(2, len(problems), figsize=(5.2 * len(problems), 7.5), squeeze=False)
    for col, prob in enumerate(problems):
        prow = [r for r in rows if r["problem"] == prob]
        F_ref = min(r["objective"] - r["gap"] for r in prow)
        floor = 1e-16 * max(1.0, abs(F_ref))
        for solver in dict.fromkeys(r["solver"] for r in prow):
            srow = [r for r in prow if r["solver"] == solver]
            it = np.array([r["iteration"] for r in srow])
            tm = np.array([r["time"] for r in srow])
            gap = np.maximum(np.array([r["gap"] for r in srow]), floor)
            up = np.array([r["increase"] for r in srow], dtype=bool)
            for ax, x in ((axes[0, col], it), (axes[1, col], np.maximum(tm, 1e-6))):
                ax.plot(x, gap, marker=".", ms=3, lw=1.2, label=solver)
                if up.any():
                    ax.plot(x[up], gap[up], "x", color="red", ms=7, mew=1.8,
                            label=f"{solver}: F increased ({int(up.sum())}x)")
        axes[0, col].set_title(f"{prob}\nF_ref = {F_ref:.10g}", fontsize=9)
        axes[0, col].set_xlabel("iteration")
        axes[1, col].set_xlabel("wall time (s, cumulative)")
        axes[1, col].set_xscale("log")
        for ax in axes[:, col]:
            ax.set_yscale("log")
            ax.set_ylabel("F - F_ref")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7)
    fig.suptitle("TRAL convergence: objective gap to the best certified partial optimum", fontsize=11)
    fig.tight_layout()
    try:
        return atomic_write(png_path, lambda fh: fig.savefig(fh, dpi=120, format="png"), binary=True)
    finally:
        plt.close(fig)
