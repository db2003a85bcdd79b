"""The TRAL model (paper Eq. 1–6): penalties, datafit, objective, least-squares data, conic problems."""

from .conic import ConicStep, representation_problem, u_step_problem, v_step_problem
from .datafit import TRALDatafit
from .groups import modality_slices
from .objective import ObjectiveTerms, objective_terms, tral_objective, tral_objective_terms
from .penalties import ANorm, RNorm, ball_constrained_lstsq
from .problem import TRALProblem
from .stats import LeastSquaresData

__all__ = [
    "ANorm",
    "ConicStep",
    "LeastSquaresData",
    "ObjectiveTerms",
    "RNorm",
    "TRALDatafit",
    "TRALProblem",
    "ball_constrained_lstsq",
    "modality_slices",
    "objective_terms",
    "representation_problem",
    "tral_objective",
    "tral_objective_terms",
    "u_step_problem",
    "v_step_problem",
]
