"""The solver time budget of a verification run (``convexterrain verify --time-budget``)."""

from __future__ import annotations


class SolverBudget:
    """The wall-time budget of every solver call of a suite run, and an honest account of it.

    The full-problem solvers share the budget first: each gets an equal part of what the
    earlier ones left, with one part held back for the convex-step solves (the V-step
    cross-check and Eq. 3), which then share what is left. Every call is limited by its
    share (the iterative solvers check it after each iteration, Clarabel, SCS and OSQP
    through their own time-limit options), but a limit is only checked between
    iterations and cvxpy's canonicalisation cannot be interrupted, so the time actually
    used is recorded per call and :meth:`summary` says by how much, and where, the budget
    was exceeded.
    """

    def __init__(self, seconds: float, minimum: float = 1.0):
        self.seconds, self.minimum = float(seconds), float(minimum)
        self.calls: list[tuple[str, float, float]] = []  # (what, share, seconds used)

    @property
    def used(self) -> float:
        return sum(t for _, _, t in self.calls)

    def share(self, parts_left: int) -> float:
        """An equal part of what is left for ``parts_left`` calls (at least ``minimum`` seconds)."""
        return max(self.minimum, (self.seconds - self.used) / max(parts_left, 1))

    def charge(self, what: str, share: float, seconds: float) -> None:
        self.calls.append((what, float(share), float(seconds)))

    @property
    def exceeded(self) -> float:
        return max(0.0, self.used - self.seconds)

    def summary(self) -> str:
        line = f"solver time {self.used:.1f} s of a {self.seconds:g} s budget"
        if not self.exceeded:
            return line
        what, share, t = max(self.calls, key=lambda c: c[2] - c[1])
        return (f"{line}: EXCEEDED by {self.exceeded:.1f} s (largest overrun: {what}, {t:.1f} s against its share of "
                f"{share:.1f} s; a solver checks its limit only between iterations)")

    def to_dict(self) -> dict:
        return {"seconds": self.seconds, "used": self.used, "exceeded_by": self.exceeded,
                "calls": [{"what": w, "share": s, "seconds": t} for w, s, t in self.calls]}
