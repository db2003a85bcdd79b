"""convexterrain: reference implementation of TRAL and its baselines.

The public API::

    import convexterrain as ct
    est = ct.TRAL(lam1=0.1, lam2=0.1, solver="mm").fit(X, Y, terrain, modality_sizes)
    ct.tral_objective(V, U, X, Y, Z, modality_sizes, lam1, lam2)
    ct.solve_v_step(...), ct.solve_u_step(...), ct.representation_learning(...)
    ds = ct.load_dataset(path); ds.save(path)
    ct.save_model(est, "model.npz"); ct.load_model("model.npz").estimator.predict(X)
"""

from .data import TerrainDataset, load_dataset
from .errors import DataError, SolverError
from .estimators import TRAL, VARIANTS, modality_importance
from .model_io import load_model, save_model
from .solvers import SolverResult, representation_learning, solve_u_step, solve_v_step
from .tral import TRALProblem, tral_objective, tral_objective_terms
from .tral.thresholds import lambda_max, modality_thresholds

__version__ = "0.1.0"

__all__ = [
    "TRAL",
    "VARIANTS",
    "DataError",
    "SolverError",
    "SolverResult",
    "TRALProblem",
    "TerrainDataset",
    "__version__",
    "lambda_max",
    "load_dataset",
    "load_model",
    "modality_importance",
    "modality_thresholds",
    "representation_learning",
    "save_model",
    "solve_u_step",
    "solve_v_step",
    "tral_objective",
    "tral_objective_terms",
]
