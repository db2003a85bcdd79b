"""The result type every TRAL solver returns (the loop that fills it is :class:`.base.Solver`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import DataError


@dataclass
class SolverResult:
    """What a solver did: final point, objective history, timings, status and guards.

    Attributes
    ----------
    V, U : final iterate, (d, c) and (c, r).
    objective : F(V, U) of Eq. (4) at the final iterate (exact, never a smoothed value).
    history : F at the initial point and after every completed iteration (len n_iter + 1).
    times : wall time in seconds of each completed iteration (len n_iter).
    n_iter : completed iterations.
    converged : whether the relative objective change fell below ``tol``.
    status : "converged", "max_iter" or "time_limit".
    solver : the solver's name.
    guards : every numerical guard used (smoothing ε, ridge, inner tolerances, ...).
    iterates : (V, U) after every iteration if ``keep_iterates`` was set, else empty.
    certificate : the duality gaps a certifying solver (``fast``) stopped on, else empty.
    """

    V: np.ndarray
    U: np.ndarray
    objective: float
    history: list[float]
    times: list[float]
    n_iter: int
    converged: bool
    status: str
    solver: str
    guards: dict = field(default_factory=dict)
    iterates: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    certificate: dict = field(default_factory=dict)

    @property
    def wall_time(self) -> float:
        return float(sum(self.times))

    def increases(self, rtol: float = 1e-10) -> list[int]:
        """Iterations t (1-based) where F(t) > F(t−1) by more than ``rtol`` relative."""
        return [int(t) + 1 for t in np.flatnonzero(relative_steps(self.history) > rtol)]


def relative_steps(history: object) -> np.ndarray:
    """``(F_t − F_{t−1}) / max(1, |F_{t−1}|)`` for t = 1..T: the one definition of an
    objective increase (positive entries) shared by the solvers and the verification suite."""
    h = np.asarray(history, dtype=float).ravel()
    if h.size < 2:
        return np.zeros(0)
    return (h[1:] - h[:-1]) / np.maximum(1.0, np.abs(h[:-1]))


def check_options(tol: float, max_iter: int, time_limit: float | None) -> None:
    if not (np.isfinite(tol) and tol >= 0):
        raise DataError(f"tol must be a finite number >= 0, got {tol!r}")
    if int(max_iter) != max_iter or max_iter < 0:
        raise DataError(f"max_iter must be an integer >= 0, got {max_iter!r}")
    if time_limit is not None and not time_limit > 0:
        raise DataError(f"time_limit must be > 0 seconds or None, got {time_limit!r}")
