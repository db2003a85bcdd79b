"""Reference regressors for the TRAL tables: what a user would try instead (not in the paper).

The TRAL paper compares only with other apprenticeship-learning methods. These rows answer
the next question — how good is a direct regression of the controls Y on the features X,
with no terrain representation at all? They run on exactly the splits, the feature
scaling (:class:`~.tral_protocol.FeaturePrep`: standardised on the training rows) and the
validation of the TRAL reproduction, with the common interface ``fit(X, Y, terrain,
modality_sizes)`` / ``predict(X)``:

==============  ==========================================================================
GlobalMean      the training mean of every control (the floor any method must beat)
OracleMean      the training mean control of the *true* terrain of each test row: an
                oracle NoChar (a perfect terrain classifier); familiar protocol only — on
                an unfamiliar terrain there is no training mean to look up
Ridge           ridge regression of Y on X (scikit-learn ``Ridge``), intercept unpenalised
GroupLasso      multi-task group lasso of Y on X with the modalities as groups, solved by
                the project's own U-step (see :class:`GroupLasso`)
HistGB          scikit-learn's ``HistGradientBoostingRegressor``, one model per control
==============  ==========================================================================

Hyper-parameters come from :data:`GRIDS`, chosen by the reproduction's validation over the
training runs of each fold (:func:`~.tral_protocol.select_params`); the test runs are never
seen (tested with a spy regressor).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np
from sklearn.base import BaseEstimator
from sklearn.ensemble import HistGradientBoostingRegressor
from sklearn.linear_model import Ridge as _SkRidge

from ..baselines._inputs import check_fit_inputs, check_predict_X
from ..errors import DataError, SolverError
from ..solvers import solve_u_step
from ..tral.groups import modality_slices

#: Table rows of the reference regressors, in table order.
REFERENCE_METHODS: tuple[str, ...] = ("GlobalMean", "OracleMean", "Ridge", "GroupLasso", "HistGB")

#: How the tables print them.
REFERENCE_LABELS: dict[str, str] = {
    "GlobalMean": "global mean †", "OracleMean": "oracle terrain mean †", "Ridge": "ridge Y ~ X †",
    "GroupLasso": "group lasso Y ~ X †", "HistGB": "gradient boosting †",
}

#: Rows that need the true terrain of the test rows (an oracle), so only the familiar protocol.
ORACLES: frozenset[str] = frozenset({"OracleMean"})

#: Validation grids (one point: nothing to choose). Ridge's α is on standardised features
#: (n ≈ 2700 training rows): 1 is almost least squares, 1e4 shrinks most of the signal. The
#: group lasso's λ is a fraction of its all-zero threshold λ_max (two points: each fit takes
#: seconds). Boosting's grid is its number of trees at a fixed learning rate, the parameter
#: its accuracy depends on most. Grids were fixed before the full run.
GRIDS: dict[str, list[dict]] = {
    "GlobalMean": [{}],
    "OracleMean": [{}],
    "Ridge": [{"alpha": a} for a in (1.0, 10.0, 100.0, 1000.0, 10000.0)],
    "GroupLasso": [{"lam_ratio": r} for r in (0.003, 0.03)],
    "HistGB": [{"max_iter": k} for k in (30, 100)],
}


class _Reference(BaseEstimator):
    """Shared input handling; parameters (``get_params`` / ``set_params``) from scikit-learn's base class."""

    def _fit_inputs(self, X: object, Y: object, terrain: object, modality_sizes: Sequence[int] | None):
        X, Y, classes, codes, sizes = check_fit_inputs(X, Y, terrain, modality_sizes)
        self.n_features_in_ = X.shape[1]
        self.y_mean_ = Y.mean(axis=0)
        return X, Y, classes, codes, sizes


class GlobalMean(_Reference):
    """Predicts the training mean of every control, whatever the features."""

    def fit(self, X: object, Y: object, terrain: object, modality_sizes: Sequence[int] | None = None) -> GlobalMean:
        self._fit_inputs(X, Y, terrain, modality_sizes)
        return self

    def predict(self, X: object) -> np.ndarray:
        X = check_predict_X(self, X)
        return np.tile(self.y_mean_, (X.shape[0], 1))


class OracleMean(_Reference):
    """The training mean control of each test row's true terrain (an oracle; needs ``terrain``).

    This is NoChar with a perfect classifier: the best any "classify, then act as on that
    terrain" method can do. It is told the answer to the classification, so it is a bound,
    not a method; ``predict`` raises a ``DataError`` for a terrain without training rows.
    """

    def fit(self, X: object, Y: object, terrain: object, modality_sizes: Sequence[int] | None = None) -> OracleMean:
        _, Y, classes, codes, _ = self._fit_inputs(X, Y, terrain, modality_sizes)
        self.classes_ = classes
        self.controls_ = np.stack([Y[codes == k].mean(axis=0) for k in range(classes.size)])
        return self

    def predict(self, X: object, terrain: object = None) -> np.ndarray:
        X = check_predict_X(self, X)
        if terrain is None:
            raise DataError("OracleMean.predict needs the true terrain of every row (it is an oracle)")
        t = np.asarray(terrain)
        if t.shape != (X.shape[0],):
            raise DataError(f"terrain must have shape ({X.shape[0]},), got {t.shape}")
        idx = np.searchsorted(self.classes_, t)
        known = (idx < self.classes_.size) & (self.classes_[np.minimum(idx, self.classes_.size - 1)] == t)
        if not known.all():
            raise DataError(f"terrain {t[~known][0]!r} has no training rows: the oracle has no mean to look up")
        return self.controls_[idx]


class Ridge(_Reference):
    """Ridge regression of Y on X: min ‖X W + 1bᵀ − Y‖² + α‖W‖², the intercept b unpenalised."""

    def __init__(self, alpha: float = 1.0) -> None:
        self.alpha = alpha

    def fit(self, X: object, Y: object, terrain: object, modality_sizes: Sequence[int] | None = None) -> Ridge:
        X, Y, *_ = self._fit_inputs(X, Y, terrain, modality_sizes)
        if not (np.isfinite(self.alpha) and self.alpha > 0):
            raise DataError(f"alpha must be a positive finite number, got {self.alpha!r}")
        self.model_ = _SkRidge(alpha=float(self.alpha)).fit(X, Y)
        return self

    def predict(self, X: object) -> np.ndarray:
        return self.model_.predict(check_predict_X(self, X)).reshape(-1, self.y_mean_.size)


class GroupLasso(_Reference):
    r"""Multi-task group lasso of Y on X over the modalities, by the project's U-step.

    .. math:: \min_W \|X W - (Y - \bar y)\|_F^2 + \lambda \sum_j \|W^j\|_F

    with ``W^j`` modality j's block of rows. This is the U-step of Eq. (4),
    ``min_U ‖XVU − Y‖² + λ2 ‖VU‖_A``, at ``V = I`` (so c = d and ``‖VU‖_A = Σ_j ‖U^j‖_F``,
    Eq. 5): TRAL's behaviour term without its terrain representation. It is solved by
    :func:`convexterrain.solvers.solve_u_step` with the ``fast`` solver (exact zeros of whole
    modalities, duality-gap stop). The intercept is the training mean of Y, unpenalised:
    the columns of X are centred on the training rows (``FeaturePrep``), so the mean is the
    exact minimiser over the intercept. ``λ = lam_ratio · λ_max`` with
    ``λ_max = max_j 2‖X^jᵀ (Y − ȳ)‖_F``, the smallest λ at which W = 0.

    Attributes
    ----------
    coef_ : (d, r) W.  selected_ : (m,) bool, the modalities with a nonzero block.
    """

    def __init__(self, lam_ratio: float = 0.01, solver: str = "fast") -> None:
        self.lam_ratio = lam_ratio
        self.solver = solver

    def fit(self, X: object, Y: object, terrain: object, modality_sizes: Sequence[int] | None = None) -> GroupLasso:
        X, Y, _, _, sizes = self._fit_inputs(X, Y, terrain, modality_sizes)
        if not (np.isfinite(self.lam_ratio) and self.lam_ratio > 0):
            raise DataError(f"lam_ratio must be a positive finite number, got {self.lam_ratio!r}")
        self.x_mean_ = X.mean(axis=0)  # zero after FeaturePrep; kept so any X gives an exact intercept
        Xc, Yc = X - self.x_mean_, Y - self.y_mean_
        blocks = modality_slices(sizes)
        self.lam_max_ = max(2.0 * float(np.linalg.norm(Xc[:, g].T @ Yc)) for g in blocks)
        self.lam_ = float(self.lam_ratio) * self.lam_max_
        try:
            self.coef_ = solve_u_step(Xc, Yc, np.eye(X.shape[1]), sizes, self.lam_, solver=self.solver)
            self.solver_used_ = self.solver
        except SolverError as exc:
            # The fast U-step can stall on tiny, rank-deficient folds (seen on the --quick data);
            # the same convex problem is then solved by the project's IRLS (mm) U-step, and said.
            if self.solver == "mm":
                raise
            warnings.warn(f"GroupLasso: {self.solver} failed ({exc}); solved by mm instead", RuntimeWarning,
                          stacklevel=2)
            self.coef_ = solve_u_step(Xc, Yc, np.eye(X.shape[1]), sizes, self.lam_, solver="mm")
            self.solver_used_ = "mm"
        self.selected_ = np.array([bool(np.any(self.coef_[g])) for g in blocks])
        return self

    def predict(self, X: object) -> np.ndarray:
        X = check_predict_X(self, X)
        return (X - self.x_mean_) @ self.coef_ + self.y_mean_


class HistGB(_Reference):
    """Histogram gradient boosting (scikit-learn), one independent model per control.

    ``early_stopping`` is off: its validation split is by rows, which would put frames of
    one run on both sides; the number of trees is chosen by the reproduction's grouped
    validation instead. ``controls`` lists the columns of Y that are boosted; the others are
    predicted by their training mean. The reproduction boosts only the scored ground
    velocity: each control has its own model, so this changes no number of the tables and
    halves the cost.
    """

    def __init__(self, max_iter: int = 100, learning_rate: float = 0.1, controls: tuple[int, ...] | None = None,
                 random_state: int = 0) -> None:
        self.max_iter = max_iter
        self.learning_rate = learning_rate
        self.controls = controls
        self.random_state = random_state

    def fit(self, X: object, Y: object, terrain: object, modality_sizes: Sequence[int] | None = None) -> HistGB:
        X, Y, *_ = self._fit_inputs(X, Y, terrain, modality_sizes)
        cols = range(Y.shape[1]) if self.controls is None else self.controls
        if any(not 0 <= int(k) < Y.shape[1] for k in cols):
            raise DataError(f"controls {tuple(cols)} out of range for Y with {Y.shape[1]} columns")
        self.models_ = {int(k): HistGradientBoostingRegressor(
            max_iter=int(self.max_iter), learning_rate=float(self.learning_rate), early_stopping=False,
            random_state=self.random_state).fit(X, Y[:, k]) for k in cols}
        return self

    def predict(self, X: object) -> np.ndarray:
        X = check_predict_X(self, X)
        out = np.tile(self.y_mean_, (X.shape[0], 1))
        for k, model in self.models_.items():
            out[:, k] = model.predict(X)
        return out


ESTIMATORS: dict[str, type] = {"GlobalMean": GlobalMean, "OracleMean": OracleMean, "Ridge": Ridge,
                               "GroupLasso": GroupLasso, "HistGB": HistGB}


def make_reference(method: str, params: dict, scored: int) -> _Reference:
    """A fresh reference regressor of a table row (``scored``: the column of Y the tables score)."""
    if method == "HistGB":
        return HistGB(controls=(scored,), **params)
    return ESTIMATORS[method](**params)


def reference_rows(protocol: str) -> tuple[str, ...]:
    """The reference rows of a protocol's table: the oracle only where the test terrain was trained on."""
    return tuple(m for m in REFERENCE_METHODS if protocol == "familiar" or m not in ORACLES)
