"""``TRAL`` as a scikit-learn estimator: the applicable parts of scikit-learn's estimator checks.

scikit-learn's fit-based checks call ``fit(X, y)``; TRAL's is ``fit(X, Y, terrain)`` (the
controls *and* the terrain labels, Eq. 4), so those checks cannot run as written. The
parameter, clone and repr checks run as they are (``SKLEARN_CHECKS``); the properties the
fit-based checks test are asserted below on ``fit(X, Y, terrain)`` (fit returns self, does
not change its parameters, is idempotent, refuses a wrong number of features, score is R²).
"""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.metrics import r2_score
from sklearn.utils import estimator_checks as ec

import convexterrain as ct
from convexterrain.solvers import MM, Alternating

#: The checks of sklearn.utils.estimator_checks that do not call fit(X, y).
SKLEARN_CHECKS = [
    ec.check_estimator_cloneable,
    ec.check_estimator_repr,
    ec.check_no_attributes_set_in_init,
    ec.check_get_params_invariance,
    ec.check_set_params,
    ec.check_parameters_default_constructible,
    ec.check_do_not_raise_errors_in_init_or_set_params,
    ec.check_estimator_tags_renamed,
    ec.check_valid_tag_types,
    ec.check_mixin_order,
]

SIZES = (3, 3, 2)


def _data(seed: int = 0, n: int = 80):
    rng = np.random.default_rng(seed)
    terrain = rng.integers(0, 3, n)
    X = rng.standard_normal((n, sum(SIZES)))
    X[:, :3] += 4 * np.eye(3)[terrain]
    Y = np.eye(3)[terrain] @ rng.standard_normal((3, 2)) + 0.05 * rng.standard_normal((n, 2))
    return X, Y, terrain


@pytest.mark.parametrize("check", SKLEARN_CHECKS, ids=lambda c: c.__name__)
@pytest.mark.parametrize("estimator", [ct.TRAL(), ct.TRAL(lam1=0.3, solver=MM(eps=1e-9), modality_sizes=SIZES)],
                         ids=["default", "solver-object"])
def test_sklearn_estimator_checks_that_apply(estimator, check):
    check(type(estimator).__name__, estimator)


def test_modality_sizes_in_the_constructor_or_in_fit_give_the_same_fit():
    X, Y, terrain = _data()
    a = ct.TRAL(modality_sizes=SIZES, tol=1e-10).fit(X, Y, terrain)
    b = ct.TRAL(tol=1e-10).fit(X, Y, terrain, SIZES)
    np.testing.assert_array_equal(a.V_, b.V_)
    assert a.objective_ == b.objective_
    with pytest.raises(ct.DataError, match="modality_sizes is missing"):
        ct.TRAL().fit(X, Y, terrain)
    with pytest.raises(ct.DataError, match="differ from the constructor"):
        ct.TRAL(modality_sizes=SIZES).fit(X, Y, terrain, (4, 4))


def test_fit_returns_self_keeps_its_params_and_is_idempotent():
    X, Y, terrain = _data(1)
    est = ct.TRAL(lam1=0.2, lam2=0.05, modality_sizes=SIZES)
    before = clone(est).get_params()
    assert est.fit(X, Y, terrain) is est
    assert est.get_params() == before  # check_dont_overwrite_parameters / check_estimators_overwrite_params
    V1, U1 = est.V_.copy(), est.U_.copy()
    est.fit(X, Y, terrain)  # check_fit_idempotent
    np.testing.assert_array_equal(est.V_, V1)
    np.testing.assert_array_equal(est.U_, U1)
    # A clone is unfitted and fits to the same answer (check_estimators_unfitted, clone).
    twin = clone(est)
    assert not hasattr(twin, "V_")
    with pytest.raises(ct.DataError, match="not fitted"):
        twin.predict(X)
    np.testing.assert_array_equal(twin.fit(X, Y, terrain).V_, V1)
    # check_n_features_in: the fitted number of features, and a clear error for another.
    assert est.n_features_in_ == X.shape[1]
    with pytest.raises(ct.DataError, match="features"):
        est.predict(X[:, :-1])


def test_score_is_the_variance_weighted_r2_of_the_controls():
    X, Y, terrain = _data(2)
    est = ct.TRAL(lam1=0.1, lam2=0.1, modality_sizes=SIZES).fit(X, Y, terrain)
    assert est.score(X, Y) == pytest.approx(r2_score(Y, est.predict(X), multioutput="variance_weighted"), rel=1e-12)
    assert est.score(X, Y) > 0.5  # far better than the mean: the controls follow the terrain the features reveal


def test_a_solver_object_takes_the_estimators_shared_options():
    X, Y, terrain = _data(3)
    by_name = ct.TRAL(solver="alternating", solver_options={"conic": "scs"}, max_iter=3, modality_sizes=SIZES)
    by_object = ct.TRAL(solver=Alternating(conic="scs"), max_iter=3, modality_sizes=SIZES)
    assert by_name.fit(X, Y, terrain).result_.solver == by_object.fit(X, Y, terrain).result_.solver == \
        "alternating[scs]"
    assert by_object.n_iter_ == 3 and by_object.objective_ == pytest.approx(by_name.objective_, rel=1e-12)
    assert by_object.solver.max_iter == Alternating.default_max_iter  # the user's object is not changed
    with pytest.raises(ValueError, match="solver_options is for a solver given by name"):
        ct.TRAL(solver=MM(), solver_options={"eps": 1e-9}, modality_sizes=SIZES).fit(X, Y, terrain)


def test_a_model_file_keeps_the_constructor_modality_sizes_and_the_solver_shorthand(tmp_path):
    from convexterrain.model_io import load_model, save_model

    X, Y, terrain = _data(4)
    est = ct.TRAL(solver=Alternating(conic="scs"), max_iter=3, modality_sizes=SIZES).fit(X, Y, terrain)
    loaded = load_model(save_model(est, tmp_path / "model.npz")).estimator
    assert loaded.solver == "alternating[scs]" and tuple(loaded.modality_sizes) == SIZES
    np.testing.assert_array_equal(loaded.predict(X), est.predict(X))
    # The shorthand rebuilds the same solver class and conic solver.
    refit = clone(loaded).fit(X, Y, terrain)
    assert refit.result_.solver == "alternating[scs]" and refit.objective_ == pytest.approx(est.objective_, rel=1e-12)
