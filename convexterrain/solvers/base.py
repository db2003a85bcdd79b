"""``Solver``: the base class every TRAL solver derives from (after skglm's ``solvers/base.py``).

The base class owns what every solver shares, so a solver module writes only its step:

* the shared options (``tol``, ``max_iter``, ``time_limit``, ``keep_iterates``,
  ``callback``), validated once, in the constructor;
* the start point (the user's, or Algorithm 1 steps 1–2: :func:`.init.resolve_start`);
* the exact zero solution when (0, 0) is a global minimiser (``screens_zero``);
* the outer loop: ``(V, U) ← step(V, U)``, F of Eq. (4) after every step, the history,
  the timings, the stopping rule and the :class:`~.result.SolverResult`.

A solver also declares its *capabilities*, which the verification suite reads instead of
keeping its own tables (as cvxpy's solver interfaces declare which cones they support):

``monotone``        whether it claims that F never increases (Theorem 1's first claim)
``decrease_rtol``   the relative tolerance of that claim (its rounding and inner tolerances)
``applies_to``      whether it can solve a given problem (OSQP only QPs, for instance)

Adding a solver is one subclass in its own module and one line in ``SOLVERS``
(:mod:`convexterrain.solvers`); the test battery (tests/solvers/test_battery.py) loops over
that registry.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable
from typing import ClassVar

import numpy as np

from ..tral.problem import TRALProblem
from .init import resolve_start
from .result import SolverResult, check_options
from .screening import joint_is_zero, zero_result

Callback = Callable[[int, np.ndarray, np.ndarray, float], None]


class StepInterrupted(Exception):  # noqa: N818  (a control-flow signal, not an error the user sees)
    """Raised by a step that cannot complete; the loop stops with ``status`` at ``(V, U)``."""

    def __init__(self, status: str, V: np.ndarray, U: np.ndarray) -> None:
        super().__init__(status)
        self.status, self.V, self.U = status, V, U


class Solver:
    """Base class of the TRAL solvers (module docstring).

    Parameters
    ----------
    tol : float
        Stopping tolerance; by default the relative change of F,
        ``|F_t − F_{t−1}| <= tol · max(1, |F_{t−1}|)`` (the same rule for every solver, so
        their histories are comparable). ``None``: the class's ``default_tol``.
    max_iter : int
        Outer iterations. ``None``: the class's ``default_max_iter``.
    time_limit : float or None
        Wall-time limit in seconds, checked after every iteration.
    keep_iterates : bool
        Keep (V, U) after every iteration in ``SolverResult.iterates``.
    callback : callable(t, V, U, F) or None
        Called after every iteration.
    """

    #: Registry name and result label.
    name: ClassVar[str] = ""
    #: Whether the solver claims that F never increases beyond ``decrease_rtol``.
    monotone: ClassVar[bool] = True
    #: Relative size of a step up of F that still counts as no increase (verification.decrease).
    decrease_rtol: ClassVar[float] = 1e-9
    #: Return the exact solution (0, 0) without iterating when it is a global minimiser.
    screens_zero: ClassVar[bool] = False
    default_tol: ClassVar[float] = 1e-8
    default_max_iter: ClassVar[int] = 500

    def __init__(self, *, tol: float | None = None, max_iter: int | None = None, time_limit: float | None = None,
                 keep_iterates: bool = False, callback: Callback | None = None) -> None:
        self.tol = self.default_tol if tol is None else tol
        self.max_iter = self.default_max_iter if max_iter is None else max_iter
        self.time_limit = time_limit
        self.keep_iterates = keep_iterates
        self.callback = callback
        self.check()

    def check(self) -> None:
        """Validate the options (once, here, not in the loop); subclasses add their own."""
        check_options(self.tol, self.max_iter, self.time_limit)

    def replace(self, **changes: object) -> Solver:
        """A copy with some options changed (validated), e.g. ``solver.replace(tol=1e-10)``."""
        new = copy.copy(self)
        for key, value in changes.items():
            if not hasattr(self, key):
                raise TypeError(f"{type(self).__name__} has no option {key!r}")
            setattr(new, key, value)
        new.check()
        return new

    # ------------------------------------------------------------ capabilities
    @property
    def label(self) -> str:
        """The name in results and reports (e.g. ``alternating[scs]``)."""
        return self.name

    def applies_to(self, problem: TRALProblem) -> str | None:
        """``None`` if this solver can solve ``problem``, else the reason it cannot."""
        return None

    def guards(self, problem: TRALProblem) -> dict:
        """Every numerical guard of the run (smoothing, ridge, inner tolerances...), for the result."""
        return {}

    # ------------------------------------------------------------ the algorithm
    def setup(self, problem: TRALProblem) -> None:
        """Per-problem preparation (factorisations, cvxpy problems) before the loop."""

    def step(self, problem: TRALProblem, V: np.ndarray, U: np.ndarray, F: float) -> tuple[np.ndarray, np.ndarray]:
        """One outer iteration from (V, U), where F = F(V, U)."""
        raise NotImplementedError

    def stop(self, problem: TRALProblem, V: np.ndarray, U: np.ndarray, history: list[float]) -> bool:
        """Whether the loop has converged after the iteration that produced ``history[-1]``."""
        return abs(history[-1] - history[-2]) <= self.tol * max(1.0, abs(history[-2]))

    def finish(self, problem: TRALProblem, result: SolverResult) -> SolverResult:
        """Hook to complete the result (a certificate, say)."""
        return result

    # ------------------------------------------------------------ the loop
    def solve(self, problem: TRALProblem, V0: np.ndarray | None = None, U0: np.ndarray | None = None) -> SolverResult:
        """Minimise Eq. (4) from (V0, U0) (default: Algorithm 1 steps 1–2).

        Raises
        ------
        ValueError
            When the solver does not apply to ``problem`` (:meth:`applies_to`).
        """
        reason = self.applies_to(problem)
        if reason is not None:
            raise ValueError(reason)
        V, U = resolve_start(problem, V0, U0)
        self.setup(problem)
        guards = self.guards(problem)
        if self.screens_zero and joint_is_zero(problem):  # exact zeros, which iterations only approach
            return zero_result(problem, V, U, self.label, guards)
        return self.finish(problem, self._iterate(problem, V, U, guards))

    def _iterate(self, problem: TRALProblem, V: np.ndarray, U: np.ndarray, guards: dict) -> SolverResult:
        history = [problem.objective(V, U)]
        times: list[float] = []
        iterates: list[tuple[np.ndarray, np.ndarray]] = []
        status, converged = "max_iter", False
        start = time.perf_counter()
        for t in range(1, int(self.max_iter) + 1):
            t0 = time.perf_counter()
            try:
                V, U = self.step(problem, V, U, history[-1])
            except StepInterrupted as stop:
                # The last point reached is kept, as one more (zero-time) entry of the history.
                status, V, U = stop.status, stop.V, stop.U
                history.append(problem.objective(V, U))
                times.append(0.0)
                break
            f = problem.objective(V, U)
            times.append(time.perf_counter() - t0)
            history.append(f)
            if self.keep_iterates:
                iterates.append((V.copy(), U.copy()))
            if self.callback is not None:
                self.callback(t, V, U, f)
            if self.stop(problem, V, U, history):
                status, converged = "converged", True
                break
            if self.time_limit is not None and time.perf_counter() - start >= self.time_limit:
                status = "time_limit"
                break
        return SolverResult(V=V, U=U, objective=history[-1], history=history, times=times, n_iter=len(times),
                            converged=converged, status=status, solver=self.label, guards=dict(guards),
                            iterates=iterates)

    def to_spec(self) -> str:
        """The shorthand that rebuilds this solver class (model files store it; other options are not kept)."""
        return self.label

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.label!r}, tol={self.tol:g}, max_iter={self.max_iter})"
