"""The contract over the baselines and planners: bad data raises ``DataError`` from every fit / predict.

Covers the TRAL comparison baselines (NoChar, LfD, SMAL), the PU classifiers (PNB, POS),
RTILE's model and the planning layer (E* navigation, gradient tracing, the path follower
and the predicted costs). Each hostile input (NaN, inf, strings, complex, ragged, None,
wrong shapes, empty arrays, one class, mismatched lengths, bad parameters) must give a
``DataError``; hypothesis then throws arrays of any dtype and shape at ``fit`` and
``predict``, which must give finite predictions or a ``DataError`` and nothing else.
Inputs where NaN or inf mean something (an unknown cell, an obstacle) are tested as
accepted, with that meaning.
"""

from __future__ import annotations

import importlib
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from convexterrain import DataError
from convexterrain.baselines.lfd import LfD
from convexterrain.baselines.nochar import NoChar
from convexterrain.baselines.pu import ElkanNoto, PositiveNaiveBayes
from convexterrain.baselines.smal import SMAL
from convexterrain.planning import costs, follower, navigation
from convexterrain.repro.rtile_agent import BOUNDS, make_model

trace = importlib.import_module("convexterrain.planning.trace").trace  # the package rebinds the name

RNG = np.random.default_rng(0)
N, D = 24, 4
X = RNG.standard_normal((N, D))
Y = RNG.standard_normal((N, 2))
T = np.repeat([0, 1], N // 2)
SMALL = {"NoChar": lambda: NoChar(), "LfD": lambda: LfD(n_components=1, n_pca=2), "SMAL": lambda: SMAL(window=2)}


def hostile(A: np.ndarray) -> dict[str, object]:
    """Damaged versions of a valid numeric array ``A`` (2-D)."""
    nan, inf = A.copy(), A.copy()
    nan.flat[0], inf.flat[1] = np.nan, np.inf
    return {"nan": nan, "inf": inf, "numeric strings": A.astype(str), "complex": A + 1j,
            "ragged": [[1.0, 2.0], [3.0]], "none": None, "1-D": A[:, 0], "3-D": A[None], "empty": A[:0],
            "object strings": A.astype(str).astype(object)}


# ----------------------------------------------------------------- TRAL baselines
@pytest.mark.parametrize("name", SMALL)
@pytest.mark.parametrize("case", list(hostile(X)))
def test_tral_baselines_refuse_hostile_features(name, case):
    with pytest.raises(DataError):
        SMALL[name]().fit(hostile(X)[case], Y, T)
    model = SMALL[name]().fit(X, Y, T)
    if case != "1-D":  # a 1-D X is refused in predict too, but as a wrong shape below
        with pytest.raises(DataError):
            model.predict(hostile(X)[case])


@pytest.mark.parametrize("name", SMALL)
@pytest.mark.parametrize(("what", "args"), [
    ("Y with NaN", (X, np.where(Y > 1, np.nan, Y), T)),
    ("Y as strings", (X, Y.astype(str), T)),
    ("Y one row short", (X, Y[:-1], T)),
    ("terrain one short", (X, Y, T[:-1])),
    ("terrain 2-D", (X, Y, T[:, None])),
    ("terrain continuous floats", (X, Y, T + 0.5)),
    ("terrain NaN", (X, Y, np.where(T, np.nan, 0.0))),
    ("terrain None", (X, Y, None)),
    ("terrain mixed kinds", (X, Y, ["a", 1] * (N // 2))),
    ("one terrain class", (X, Y, np.zeros(N, int))),
    ("modality sizes not summing to d", (X, Y, T, (2, 1))),
])
def test_tral_baselines_refuse_hostile_targets_and_labels(name, what, args):
    with pytest.raises(DataError):
        SMALL[name]().fit(*args)


@pytest.mark.parametrize("name", SMALL)
def test_tral_baselines_predict_checks_fit_and_width(name):
    with pytest.raises(DataError, match="not fitted"):
        SMALL[name]().predict(X)
    with pytest.raises(DataError, match="features"):
        SMALL[name]().fit(X, Y, T).predict(X[:, :-1])


@pytest.mark.parametrize("name", SMALL)
def test_tral_baselines_take_terrain_names_as_labels_by_the_one_label_rule(name):
    # scikit-learn's rule, as TRAL: string labels are classes, and come back as themselves.
    names = np.array(["grass", "rock"])[T]
    by_name = SMALL[name]().fit(X, Y, names)
    by_code = SMALL[name]().fit(X, Y, T)
    if hasattr(by_code, "classes_"):  # LfD regresses controls and keeps no classes
        assert list(by_name.classes_) == ["grass", "rock"]
    np.testing.assert_array_equal(by_name.predict(X), by_code.predict(X))
    if hasattr(by_name, "predict_terrain"):
        assert set(by_name.predict_terrain(X)) <= {"grass", "rock"}


def test_smal_refuses_bad_run_ids():
    model = SMAL(window=2).fit(X, Y, T)
    for run_ids in (np.array(["a"] * N), np.zeros(N - 1, int), np.zeros(N) + 0.5):
        with pytest.raises(DataError, match="run_ids"):
            model.predict(X, run_ids)


@settings(deadline=None, max_examples=40, suppress_health_check=[HealthCheck.too_slow])
@given(Xh=hnp.arrays(hnp.scalar_dtypes(), hnp.array_shapes(min_dims=1, max_dims=3, min_side=0, max_side=8)),
       name=st.sampled_from(sorted(SMALL)))
def test_tral_baselines_any_array_fits_finitely_or_is_refused(Xh, name):
    n = Xh.shape[0]
    labels = np.arange(n) % 2
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            model = SMALL[name]().fit(Xh, np.ones((n, 2)) * labels[:, None], labels)
        except DataError:
            return
        assert np.all(np.isfinite(model.predict(Xh)))


# ----------------------------------------------------------------- PU classifiers
W = RNG.integers(0, 20, (N, 3))
LAB = np.arange(N) % 3 == 0
PU = {"PNB": PositiveNaiveBayes, "POS": ElkanNoto}


@pytest.mark.parametrize("cls", PU.values(), ids=PU)
@pytest.mark.parametrize("case", ["nan", "inf", "numeric strings", "complex", "ragged", "none", "3-D", "empty",
                                  "object strings", "negative", "outside the vocabulary", "fractional"])
def test_pu_classifiers_refuse_hostile_words(cls, case):
    bad = {**hostile(W.astype(float)), "negative": W - 5, "outside the vocabulary": W + 20, "fractional": W + 0.5}[case]
    with pytest.raises(DataError):
        cls(n_words=20).fit(bad, LAB)
    with pytest.raises(DataError):
        cls(n_words=20).fit(W, LAB).predict_proba(bad)


@pytest.mark.parametrize("cls", PU.values(), ids=PU)
@pytest.mark.parametrize(("what", "kwargs", "labelled", "local_map"), [
    ("labelled as strings", {}, LAB.astype(str), None),
    ("labelled NaN", {}, np.where(LAB, np.nan, 0.0), None),
    ("labelled 0/1/2", {}, LAB * 2, None),
    ("labelled one short", {}, LAB[:-1], None),
    ("labelled None", {}, None, None),
    ("no positive cell", {}, np.zeros(N, bool), None),
    ("local_map one short", {}, LAB, np.zeros(N - 1)),
    ("local_map 2-D", {}, LAB, np.zeros((N, 1))),
    ("prior NaN", {"prior": np.nan}, LAB, None),
    ("prior a string", {"prior": "0.5"}, LAB, None),
    ("prior None", {"prior": None}, LAB, None),
    ("alpha 1", {"alpha": 1.0}, LAB, None),
    ("n_words 0", {"n_words": 0}, LAB, None),
    ("n_words a string", {"n_words": "20"}, LAB, None),
    ("n_words fractional", {"n_words": 20.5}, LAB, None),
])
def test_pu_classifiers_refuse_hostile_labels_and_parameters(cls, what, kwargs, labelled, local_map):
    with pytest.raises(DataError):
        cls(**{"n_words": 20, **kwargs}).fit(W, labelled, local_map)


# ----------------------------------------------------------------- RTILE
def _samples(n: int = 12) -> dict[str, np.ndarray]:
    return {k: RNG.uniform(np.array(b)[:, 0], np.array(b)[:, 1], (n, len(b))) for k, b in BOUNDS.items()}


@pytest.mark.parametrize("sub", ["appearance", "softness"])
@pytest.mark.parametrize("case", list(hostile(np.ones((3, 3)))))
def test_rtile_learn_refuses_hostile_features(sub, case):
    good = _samples()
    with pytest.raises(DataError):
        make_model().learn({**good, sub: hostile(good[sub])[case]})


@pytest.mark.parametrize("method", ["peaked", "exact", "pessimistic"])
@pytest.mark.parametrize("case", ["nan", "inf", "numeric strings", "complex", "ragged", "none", "3-D"])
def test_rtile_predict_refuses_hostile_features(method, case):
    model = make_model()
    model.learn(_samples())
    F_r = _samples()["appearance"]
    with pytest.raises(DataError):
        model.predict(hostile(F_r)[case], "softness", method, metric=lambda F: np.linalg.norm(F, axis=1))


def test_rtile_refuses_bad_batches_and_names():
    model = make_model()
    good = _samples()
    for bad in (good["softness"], {"nope": good["softness"]}, {**good, "softness": good["softness"][:-1]}):
        with pytest.raises(DataError):
            model.learn(bad)
    model.learn(good)
    with pytest.raises(DataError, match="local subspace"):
        model.predict(good["appearance"], "appearance")
    with pytest.raises(DataError, match="method"):
        model.predict(good["appearance"], "softness", "nope")
    with pytest.raises(DataError, match="metric"):
        model.predict(good["appearance"], "softness", "pessimistic")


# ----------------------------------------------------------------- planning
COST = np.ones((8, 9))


@pytest.mark.parametrize("case", ["nan", "numeric strings", "complex", "ragged", "none", "1-D", "3-D", "empty"])
def test_navigation_refuses_hostile_costs(case):
    with pytest.raises(DataError):
        navigation.navigation_function(hostile(COST)[case], (4, 4))
    inc = navigation.IncrementalNavigation(COST, (4, 4))
    with pytest.raises(DataError):
        inc.set_cost(hostile(COST)[case])


@pytest.mark.parametrize("goal", [(50, 50), (-1, 0), (1.5, 2), ("a", 1), (np.nan, 1), (True, 1), None, (1,)])
def test_navigation_refuses_bad_goals(goal):
    with pytest.raises(DataError):
        navigation.navigation_function(COST, goal)


def test_navigation_takes_inf_as_an_obstacle_and_zero_or_negative_cost_is_refused():
    wall = COST.copy()
    wall[:, 4] = np.inf
    T = navigation.navigation_function(wall, (4, 1))
    assert np.isinf(T[:, 5:]).all() and np.isfinite(T[:, :4]).all()
    for bad in (0 * COST, -COST):
        with pytest.raises(DataError, match="> 0"):
            navigation.navigation_function(bad, (4, 4))


@pytest.mark.parametrize(("what", "kwargs"), [
    ("T with NaN", {"T": "nan"}), ("T as strings", {"T": "numeric strings"}), ("T 1-D", {"T": "1-D"}),
    ("T empty", {"T": "empty"}), ("start NaN", {"start": (np.nan, 1.0)}), ("start outside", {"start": (100.0, 1.0)}),
    ("start a string", {"start": ("a", 1)}), ("start None", {"start": None}), ("start 1 number", {"start": (1.0,)}),
    ("step 0", {"step": 0}), ("step NaN", {"step": np.nan}), ("step a string", {"step": "x"}),
    ("goal_radius negative", {"goal_radius": -1}), ("max_steps 0", {"max_steps": 0}),
    ("max_steps 2.5", {"max_steps": 2.5}),
])
def test_trace_refuses_hostile_inputs(what, kwargs):
    T = navigation.navigation_function(COST, (4, 4))
    args = {"T": T, "start": (1.0, 1.0)}
    for k in ("T", "start"):
        if k in kwargs:
            args[k] = hostile(T)[kwargs.pop(k)] if k == "T" else kwargs.pop(k)
    with pytest.raises(DataError):
        trace(args["T"], args["start"], **kwargs)


def test_follower_and_virtual_wheel_refuse_non_numbers():
    for bad in (hostile(np.ones((4, 2)))[k] for k in ("nan", "numeric strings", "ragged", "none", "empty", "1-D")):
        with pytest.raises(DataError):
            follower.PathFollower(bad)
    pf = follower.PathFollower(np.c_[np.linspace(0, 5, 6), np.zeros(6)])
    for pose in ((np.nan, 0, 0), ("a", 0, 0), (None, 0, 0), (0, 0, np.inf)):
        with pytest.raises(DataError):
            pf.command(*pose)
    for args in ((np.nan, 0.1), ("1", 0.1), (None, 0.1), (0.1, 0.1, np.inf)):
        with pytest.raises(DataError):
            follower.virtual_wheel(*args)


def test_costs_refuse_non_numbers_and_keep_nan_as_unknown():
    for bad in ("1.0", None, np.ones(3) + 1j, [[1.0], [1.0, 2.0]], ["a", "b"]):
        for f in (costs.speed_to_cost, lambda v: costs.predicted_cost(v, 1.0), costs.RunningMidrange().update):
            with pytest.raises(DataError):
                f(bad)
    with pytest.raises(DataError):
        costs.speed_to_cost(np.array([0.5, np.nan]))  # a speed must be known
    for m_mid in ("x", None, np.inf, np.ones(2)):
        with pytest.raises(DataError):
            costs.predicted_cost(np.ones(3), m_mid)
    # NaN means "unknown": an unknown cell or an empty midrange gives no reward.
    eps = costs.EPSILON
    np.testing.assert_array_equal(costs.predicted_cost(np.array([0.5, np.nan, 2.0]), 1.0), [eps, 0, -eps])
    np.testing.assert_array_equal(costs.predicted_cost(np.array([0.5, 2.0]), np.nan), [0, 0])
    mid = costs.RunningMidrange()
    mid.update([np.nan, 1.0, 3.0, np.inf])  # non-finite measurements are not experiences
    assert mid.value == 2.0
    known = np.ones((6, 6), bool)
    for rp, kn, kw in ((np.full((6, 6), np.nan), known, {}), (np.zeros((6, 6)), known.astype(str), {}),
                       (np.zeros((6, 6)), known[:-1], {}), (np.zeros((6, 6)), known, {"dilation_radius": np.nan})):
        with pytest.raises(DataError):
            costs.process_prediction(rp, kn, **{"dilation_radius": 1.0, **kw})
    for radius in ("1", None, -1.0):
        with pytest.raises(DataError, match="dilation_radius"):
            costs.process_prediction(np.zeros((6, 6)), known, dilation_radius=radius)
    for kw in ({"r_min": 0.0}, {"r_min": "0.1"}):
        with pytest.raises(DataError, match="r_min"):
            costs.speed_to_cost(np.ones(3), **kw)
    with pytest.raises(DataError, match="eps"):
        costs.predicted_cost(np.ones(3), 1.0, eps=np.nan)
    for grid, lam in ((np.ones(3), 5), (np.ones((2, 2)), 0), (np.ones((2, 2)).astype(str), 5)):
        with pytest.raises(DataError):
            costs.to_planning_grid(grid, lam)
