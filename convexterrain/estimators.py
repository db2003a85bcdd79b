"""The ``TRAL`` estimator, scikit-learn style, above the model and the solvers.

Intercept (docs/mathematics.md §2). Eq. (4) has no bias, and with centred features ``XV`` could not
produce one-hot rows. With ``fit_intercept=True`` (default) the estimator centres X, Z and
Y with their training means, solves Eq. (4) exactly on the centred data, and restores the
means at prediction: ``ŷ = (x − x̄)ᵀ V U + ȳ`` and terrain scores ``(x − x̄)ᵀ V + z̄``.
The penalties therefore act on V and U only, never on the intercepts, and ``objective_``
is Eq. (4) on the centred data. With ``fit_intercept=False`` the data are used as given.

Consequence of centring Z (measured in ``verification/CLAIMS.md`` §8): the columns of the
centred Z sum to zero, so the representation-optimal V has rank ≤ c − 1 and F can keep
decreasing slowly while ‖U‖ grows; ``V_ @ U_`` (what predictions use) is stable, ``U_``
alone is ill-determined. With ``fit_intercept=False`` this does not arise.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ._validation import as_float_matrix, check_modality_sizes, check_rows, labels_to_one_hot
from .errors import DataError
from .solvers import SOLVERS, SolverResult, solve
from .solvers.fast_vstep import VStepState
from .tral.groups import group_sq_norms
from .tral.objective import check_lambdas
from .tral.problem import TRALProblem

#: The four variants of Sec. V-B, by name: (λ1, λ2). The paper's prose swaps which λ
#: serves classification and which behaviour; the equations are followed (docs/mathematics.md §2):
#: λ1 weighs the R-norm (terrain), λ2 the A-norm (behaviour).
VARIANTS: dict[str, tuple[float, float]] = {
    "lambda12=0": (0.0, 0.0),
    "lambda1=0": (0.0, 0.1),
    "lambda2=0": (0.1, 0.0),
    "tral": (0.1, 0.1),
}


class TRAL:
    """Joint terrain representation and apprenticeship learning (Eq. 4).

    Parameters
    ----------
    lam1 : float, default 0.1
        Weight of the R-norm ‖V‖_R (Eq. 2), modality sparsity for terrain classification.
    lam2 : float, default 0.1
        Weight of the A-norm ‖VU‖_A (Eq. 5), modality sparsity for behaviour.
    solver : {"mm", "paper", "alternating", "fast"}, default "mm"
        ``mm`` is the corrected monotone algorithm, ``paper`` Algorithm 1 as printed,
        ``alternating`` exact conic block steps; ``fast`` exact zero blocks and a
        certified stop (``tol`` is then the relative duality gap of both block steps).
    tol : float, default 1e-8
        Relative change of F at which the solver stops.
    max_iter : int, default 500
    time_limit : float or None
        Wall-time limit of the solve, seconds.
    fit_intercept : bool, default True
        Centre X, Z, Y and restore the means at prediction (module docstring).
    solver_options : dict or None
        Extra options for the solver (e.g. ``{"eps": 1e-8}`` for mm/paper,
        ``{"conic_solver": "scs"}`` for alternating).

    Attributes
    ----------
    V_ : (d, c) representation weights.  U_ : (c, r) apprenticeship weights.
    objective_ : F(V_, U_) of Eq. (4) (on centred data when ``fit_intercept``).
    history_ : F at the start and after every iteration.
    n_iter_, converged_ : iterations done and whether ``tol`` was reached.
    modality_importance_ : {"terrain": (m,), "behavior": (m,)}, each summing to 1 (docs/mathematics.md §8).
    classes_ : terrain labels in column order of V_.
    result_ : the full :class:`~convexterrain.solvers.SolverResult`.
    """

    def __init__(
        self,
        lam1: float = 0.1,
        lam2: float = 0.1,
        solver: str = "mm",
        tol: float = 1e-8,
        max_iter: int = 500,
        time_limit: float | None = None,
        fit_intercept: bool = True,
        solver_options: dict | None = None,
    ) -> None:
        self.lam1 = lam1
        self.lam2 = lam2
        self.solver = solver
        self.tol = tol
        self.max_iter = max_iter
        self.time_limit = time_limit
        self.fit_intercept = fit_intercept
        self.solver_options = solver_options

    # ------------------------------------------------------------- sklearn API
    @classmethod
    def variant(cls, name: str, **params: object) -> TRAL:
        """One of the four variants of Sec. V-B by name: see :data:`VARIANTS`."""
        if name not in VARIANTS:
            raise ValueError(f"unknown variant {name!r}; choose one of {', '.join(VARIANTS)}")
        lam1, lam2 = VARIANTS[name]
        return cls(lam1=lam1, lam2=lam2, **params)

    def get_params(self, deep: bool = True) -> dict:
        return {
            "lam1": self.lam1,
            "lam2": self.lam2,
            "solver": self.solver,
            "tol": self.tol,
            "max_iter": self.max_iter,
            "time_limit": self.time_limit,
            "fit_intercept": self.fit_intercept,
            "solver_options": self.solver_options,
        }

    def set_params(self, **params: object) -> TRAL:
        valid = self.get_params()
        for key, value in params.items():
            if key not in valid:
                raise ValueError(f"invalid parameter {key!r} for TRAL; valid: {', '.join(valid)}")
            setattr(self, key, value)
        return self

    def __repr__(self) -> str:
        defaults = TRAL().get_params()
        changed = {k: v for k, v in self.get_params().items() if v != defaults[k]}
        return f"TRAL({', '.join(f'{k}={v!r}' for k, v in changed.items())})"

    # --------------------------------------------------------------------- fit
    def fit(self, X: object, Y: object, terrain: object, modality_sizes: Sequence[int]) -> TRAL:
        """Fit V and U by minimising Eq. (4).

        Parameters
        ----------
        X : (n, d) features.  Y : (n, r) or (n,) expert controls.
        terrain : (n,) integer labels or (n, c) one-hot.
        modality_sizes : d_1..d_m, summing to d.
        """
        problem = self._prepare(X, Y, terrain, modality_sizes)
        res: SolverResult = solve(
            problem,
            self.solver,
            tol=self.tol,
            max_iter=self.max_iter,
            time_limit=self.time_limit,
            **(self.solver_options or {}),
        )
        return self._set_fitted(res, problem.modality_sizes)

    def _prepare(self, X: object, Y: object, terrain: object, modality_sizes: Sequence[int]) -> TRALProblem:
        """Validate, set classes_ and the means, and pose Eq. (4) at (lam1, lam2)."""
        if self.solver not in SOLVERS:
            raise ValueError(f"unknown solver {self.solver!r}; choose one of {', '.join(SOLVERS)}")
        X = as_float_matrix(X, "X")
        n, d = X.shape
        Y = as_float_matrix(Y, "Y", allow_1d=True)
        check_rows(Y, n, "Y")
        sizes = check_modality_sizes(modality_sizes, d)
        t = np.asarray(terrain)
        if t.ndim == 1:
            if t.shape[0] != n:
                raise DataError(f"terrain has {t.shape[0]} entries but X has {n} rows")
            if t.dtype.kind not in "iu" and not (t.dtype.kind == "f" and np.all(t == np.round(t))):
                raise DataError(f"terrain labels must be integers, got dtype {t.dtype}")
            self.classes_, codes = np.unique(t, return_inverse=True)
            Z, _ = labels_to_one_hot(codes, n)
        else:
            Z, _ = labels_to_one_hot(t, n)
            self.classes_ = np.arange(Z.shape[1])
        if Z.shape[1] < 2:
            raise DataError("terrain has a single class; TRAL needs at least two terrain types")
        if self.fit_intercept:
            self.x_mean_, self.y_mean_, self.z_mean_ = X.mean(axis=0), Y.mean(axis=0), Z.mean(axis=0)
        else:
            self.x_mean_, self.y_mean_, self.z_mean_ = np.zeros(d), np.zeros(Y.shape[1]), np.zeros(Z.shape[1])
        self.n_features_in_ = d
        Xc, Yc, Zc = X - self.x_mean_, Y - self.y_mean_, Z - self.z_mean_
        return TRALProblem.from_arrays(Xc, Yc, Zc, sizes, self.lam1, self.lam2)

    def _set_fitted(self, res: SolverResult, sizes: tuple[int, ...]) -> TRAL:
        self.result_ = res
        self.V_, self.U_ = res.V, res.U
        self.objective_, self.history_ = res.objective, list(res.history)
        self.n_iter_, self.converged_ = res.n_iter, res.converged
        self.modality_sizes_ = sizes
        self.modality_importance_ = modality_importance(res.V, res.U, sizes)
        return self

    def path(
        self, X: object, Y: object, terrain: object, modality_sizes: Sequence[int], lams: Sequence[tuple[float, float]]
    ) -> list[SolverResult]:
        """Fit Eq. (4) at every (λ1, λ2) of ``lams`` in the given order, each warm-started
        at the previous solution, on data compressed once.

        With ``solver="fast"`` the factorisation of G is computed once for the whole path
        and every result carries its duality-gap ``certificate``. Order the grid from large
        to small λ (the usual path direction: solutions grow from zero). The estimator ends
        fitted at the last point; every point's full result is returned.
        """
        pairs = [(float(a), float(b)) for a, b in lams]
        if not pairs:
            raise DataError("lams is empty: give at least one (lam1, lam2) pair")
        base = self._prepare(X, Y, terrain, modality_sizes)
        options = dict(self.solver_options or {})
        if self.solver == "fast" and "state" not in options:
            options["state"] = VStepState.build(base.data.gram, base.modality_sizes)
        results: list[SolverResult] = []
        for lam1, lam2 in pairs:
            check_lambdas(lam1, lam2)
            problem = TRALProblem(base.data, base.modality_sizes, lam1, lam2)
            warm = {"V0": results[-1].V, "U0": results[-1].U} if results else {}
            results.append(
                solve(problem, self.solver, tol=self.tol, max_iter=self.max_iter, time_limit=self.time_limit,
                      **{**options, **warm})
            )
        self.lam1, self.lam2 = pairs[-1]
        self._set_fitted(results[-1], base.modality_sizes)
        return results

    # ----------------------------------------------------------------- predict
    def _check_fitted_x(self, X: object) -> np.ndarray:
        if not hasattr(self, "V_"):
            raise DataError("this TRAL instance is not fitted yet; call fit first")
        X = as_float_matrix(X, "X", allow_1d=False)
        if X.shape[1] != self.n_features_in_:
            raise DataError(f"X has {X.shape[1]} features but the model was fitted with {self.n_features_in_}")
        return X

    def predict(self, X: object) -> np.ndarray:
        """Controls ``ŷ = (VU)ᵀ x`` (Eq. 6) plus the intercept, (n, r)."""
        X = self._check_fitted_x(X)
        return (X - self.x_mean_) @ self.V_ @ self.U_ + self.y_mean_

    def decision_function(self, X: object) -> np.ndarray:
        """Terrain scores ``Vᵀx`` plus the intercept, (n, c)."""
        X = self._check_fitted_x(X)
        return (X - self.x_mean_) @ self.V_ + self.z_mean_

    def predict_terrain(self, X: object) -> np.ndarray:
        """Terrain label of the largest score, (n,)."""
        return self.classes_[np.argmax(self.decision_function(X), axis=1)]

    def score(self, X: object, Y: object) -> float:
        """Coefficient of determination R² of the controls (scikit-learn's regressor score)."""
        pred = self.predict(X)
        Y = as_float_matrix(Y, "Y", allow_1d=True)
        check_rows(Y, pred.shape[0], "Y")
        ss_res = float(np.sum((Y - pred) ** 2))
        ss_tot = float(np.sum((Y - Y.mean(axis=0)) ** 2))
        return 1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan")


def modality_importance(V: np.ndarray, U: np.ndarray, modality_sizes: Sequence[int]) -> dict[str, np.ndarray]:
    """Normalised modality importance (Fig. 6; docs/mathematics.md §8).

    terrain_j = Σ_i ‖v_i^j‖ and behavior_j = ‖V^jU‖_F, each divided by its sum over j.
    An all-zero read-out (every block zero) has no meaningful normalisation and is
    returned as NaN.
    """
    terrain = np.sqrt(group_sq_norms(V, modality_sizes)).sum(axis=1)
    behavior = np.sqrt(group_sq_norms(V @ U, modality_sizes).sum(axis=1))

    def normalise(a: np.ndarray) -> np.ndarray:
        s = a.sum()
        return a / s if s > 0 else np.full_like(a, np.nan)

    return {"terrain": normalise(terrain), "behavior": normalise(behavior)}
