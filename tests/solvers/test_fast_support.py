"""The support prediction of the ``fast`` solver along a λ path (fast_joint.predict_support, Fast._enter)."""

import warnings

import numpy as np
import pytest

import convexterrain as ct
from convexterrain.data.synthetic import make_tral_instance
from convexterrain.estimators import ExistenceWarning
from convexterrain.solvers import fast
from convexterrain.solvers.fast_joint import joint_newton, predict_support
from convexterrain.solvers.fast_vstep import VStepState
from convexterrain.tral import TRALProblem
from convexterrain.tral.datafit import VStepDatafit


@pytest.fixture(scope="module")
def inst():
    """Eight modalities of six features; on the grid below the support grows at four of six points."""
    ds = make_tral_instance(n=600, modality_sizes=(6,) * 8, n_classes=4, n_controls=2, n_informative=3, seed=0)
    X, Y, Z, sizes = ds.X, ds.Y, ds.Z, ds.modality_sizes
    lmax = ct.lambda_max(X, Z, sizes)
    grid = [(f * lmax, f * lmax) for f in np.geomspace(0.05, 0.01, 6)]
    return X, Y, Z, sizes, grid


def _path(inst):
    X, Y, Z, sizes, grid = inst
    with warnings.catch_warnings():
        # F ≥ L_inf at the first point of this grid (docs/mathematics.md §10): irrelevant to the support.
        warnings.simplefilter("ignore", ExistenceWarning)
        return ct.TRAL(solver="fast", tol=1e-6, max_iter=500).path(X, Y, Z.argmax(axis=1), sizes, grid)


def _problem(inst, lam):
    X, Y, Z, sizes, _ = inst
    model = ct.TRAL(solver="fast")
    base = model._prepare(X, Y, Z.argmax(axis=1), sizes)
    return TRALProblem(base.data, base.modality_sizes, *lam)


def test_predicted_supports_give_the_v_step_routes_points(inst, monkeypatch):
    """The joint step on the predicted support must end where the V-step route (no prediction) ends:
    the same zero pattern at every point, F within the certificates' 1e-6, every point certified, with
    the prediction used and far fewer FISTA iterations (a prediction that never fired, or that led
    elsewhere, fails this)."""
    predicted = _path(inst)
    monkeypatch.setattr(fast, "ENTRY_ROUNDS", 0)
    v_step = _path(inst)
    assert all(r.converged for r in predicted) and all(r.converged for r in v_step)
    nnz = [int(np.count_nonzero(r.V)) for r in v_step]
    assert sum(b > a for a, b in zip(nnz, nnz[1:])) >= 3  # blocks enter along this grid
    for a, b in zip(predicted, v_step):
        assert np.array_equal(a.V != 0, b.V != 0)
        assert abs(a.objective - b.objective) <= 1e-6 * abs(b.objective)
    assert sum(r.guards["support_rounds"] for r in predicted) >= 4
    assert all(r.guards["support_rounds"] == 0 for r in v_step)
    fista = [sum(r.guards["inner_iterations"]["v"] for r in p) for p in (predicted, v_step)]
    assert 5 * fista[0] < fista[1]


def test_predict_support_names_the_entering_and_the_leaving_blocks(inst):
    """At the optimum on the old support at the new λ (the joint step's point) the blocks predicted to
    enter are those of the certified solution there; a spurious tiny block is predicted to leave; at a
    certified point nothing changes."""
    path = _path(inst)
    k = next(k for k in range(1, len(path)) if np.count_nonzero(path[k].V) > np.count_nonzero(path[k - 1].V))
    _, _, _, _, grid = inst
    p = _problem(inst, grid[k])
    state = VStepState.build(p.data.gram, p.modality_sizes)

    def predict(V, U):
        df = VStepDatafit.from_data(p.data, U)
        return predict_support(df.G, df.M, df.B, state.gram_lmax, state.block_lmax, V, U, p.modality_sizes,
                               p.lam1, p.lam2)

    V, U, _ = joint_newton(p.data, state.factor, path[k - 1].V, path[k - 1].U, p.modality_sizes, p.lam1, p.lam2,
                           1e-10 * p.objective(path[k - 1].V, path[k - 1].U))
    V_e = predict(V, U)
    assert V_e is not None and np.array_equal(V_e != 0, path[k].V != 0)
    assert p.objective(V_e, U) < p.objective(V, U)  # entered at the line search's scale: a descent
    # At the certified point nothing enters or leaves.
    assert predict(path[k].V, path[k].U) is None
    # A block of a zero modality made 1e-7 instead of 0 leaves, and only it.
    zero_rows = np.flatnonzero(~path[k].V.any(axis=1))
    assert zero_rows.size
    V_s = path[k].V.copy()
    V_s[zero_rows[0], 0] = 1e-7
    V_l = predict(V_s, path[k].U)
    assert V_l is not None and np.array_equal(V_l != 0, path[k].V != 0)
