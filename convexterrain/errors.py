"""The two ways a call into convexterrain can refuse.

``DataError`` is raised for bad input (shapes, NaN/Inf, inconsistent modality sizes,
empty terrain classes, ...). ``SolverError`` is raised when a numerical solver does not
return an optimal solution; its message names the solver and the status it reported.
"""

from __future__ import annotations


class DataError(ValueError):
    """Input data that cannot be used as given; the message says what is wrong."""


class SolverError(RuntimeError):
    """A solver finished with a status other than optimal.

    Parameters
    ----------
    message : str
        Human-readable explanation.
    solver : str, optional
        Name of the solver that failed (``"CLARABEL"``, ``"SCS"``, ``"mm"``, ...).
    status : str, optional
        The status string the solver reported.
    """

    def __init__(self, message: str, *, solver: str | None = None, status: str | None = None):
        super().__init__(message)
        self.solver = solver
        self.status = status
