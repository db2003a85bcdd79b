"""RTILE learning: Eqs. (11)–(12), batch learning and novelty detection, association counts,
inference Eqs. (7) and (10), the pessimistic variant, and the near-to-far grid."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from convexterrain import DataError
from convexterrain.baselines.rtile import CELL_SIZE, RTILE, LearningGrid, Subspace, association_counts, conditional
from convexterrain.baselines.rtile.inference import mixture_density


def terrain(rng, mean, std, n):
    return np.asarray(mean) + std * rng.standard_normal((n, len(mean)))


def two_d(name="appearance", kind="remote", n_new=5):
    return Subspace(name, [[-1, 1], [-1, 1]], kind=kind, n_new=n_new)


def test_uniform_density_and_likelihood_eq_11():
    s = two_d()
    assert s.uniform_density == pytest.approx(0.25)
    rng = np.random.default_rng(0)
    s.learn_batch(terrain(rng, [0.2, -0.3], 0.05, 40))
    k = s.classes[0]
    F = np.array([[0.2, -0.3], [0.5, 0.1]])
    ll = s.log_likelihood(F)
    assert np.allclose(ll[:, 0], np.log(0.25))
    np.testing.assert_allclose(ll[:, 1], multivariate_normal(k.mean, k.cov).logpdf(F))


def test_ml_classification_with_novelty_threshold_eq_12():
    s = Subspace("x", [[0.0, 10.0]], n_new=3)  # U = 0.1
    s.learn_batch(np.array([[1.0], [2.0], [3.0]]))  # mean 2, var 2/3
    var = s.classes[0].cov[0, 0]
    # P(F | K = 1) = U exactly at |f - 2| = r
    r = np.sqrt(-2 * var * np.log(0.1 * np.sqrt(2 * np.pi * var)))
    labels = s.classify(np.array([[2.0], [2 + r - 1e-6], [2 + r + 1e-6], [9.0]]))
    np.testing.assert_array_equal(labels, [1, 1, 0, 0])


def test_a_repeated_terrain_creates_no_class_a_new_one_does():
    rng = np.random.default_rng(1)
    s = two_d()
    lab, _ = s.learn_batch(terrain(rng, [0.0, 0.0], 0.03, 18))
    assert s.n_classes == 1 and (lab == 1).all()
    lab, _ = s.learn_batch(terrain(rng, [0.0, 0.0], 0.03, 18))  # the same terrain again
    assert s.n_classes == 1 and (lab == 1).all() and s.classes[0].n == 36
    lab, _ = s.learn_batch(terrain(rng, [-0.5, 0.6], 0.03, 18))  # a clearly new terrain
    assert s.n_classes == 2 and (lab == 2).all()
    np.testing.assert_allclose(s.classes[1].mean, [-0.5, 0.6], atol=0.03)


def test_new_class_mean_and_variance_as_in_sec_2_6():
    F = np.array([[0.1, 0.2], [0.2, 0.1], [0.3, 0.3], [0.15, 0.25], [0.25, 0.15]])
    s = two_d()
    s.learn_batch(F)
    k = s.classes[0]
    np.testing.assert_allclose(k.mean, F.mean(axis=0))
    np.testing.assert_allclose(np.diag(k.cov), F.var(axis=0) + k.min_var)  # σ² = (1/N) Σ (f − μ)²


def test_fewer_than_n_unknown_samples_wait_as_outliers():
    rng = np.random.default_rng(2)
    model = RTILE([two_d(n_new=5), Subspace("softness", [[0, 2], [0, 2]], n_new=5)])
    a = {"appearance": terrain(rng, [0.5, 0.5], 0.02, 3), "softness": terrain(rng, [1.0, 1.0], 0.02, 3)}
    lab = model.learn(a)
    assert model.remote.n_classes == 0 and (lab["appearance"] == 0).all()
    assert len(model.remote.outliers) == 3
    b = {"appearance": terrain(rng, [0.5, 0.5], 0.02, 3), "softness": terrain(rng, [1.0, 1.0], 0.02, 3)}
    model.learn(b)
    assert model.remote.n_classes == 1 and len(model.remote.outliers) == 0
    # the first three samples, outliers when learned, now carry the class they helped create
    np.testing.assert_array_equal(model.labels_["appearance"], [1] * 6)
    assert model.association("softness")[1, 1] == 6


def test_an_outlier_far_from_the_rest_is_not_absorbed_into_the_new_class():
    rng = np.random.default_rng(3)
    s = two_d()
    F = np.concatenate([terrain(rng, [0.0, 0.0], 0.02, 10), [[0.9, -0.9]]])
    lab, _ = s.learn_batch(F)
    assert s.n_classes == 1
    np.testing.assert_array_equal(lab, [1] * 10 + [0])
    assert len(s.outliers) == 1


def test_association_table_is_exactly_the_counts():
    rng = np.random.default_rng(4)
    r = rng.integers(0, 4, 200)
    lo = rng.integers(0, 3, 200)
    N = association_counts(r, lo, 3, 2)
    manual = np.zeros((4, 3), dtype=int)
    for a, b in zip(r, lo):
        manual[a, b] += 1
    np.testing.assert_array_equal(N, manual)
    P = conditional(N)
    np.testing.assert_allclose(P[1:], manual[1:] / manual[1:].sum(axis=1, keepdims=True))
    np.testing.assert_array_equal(P[0], [1, 0, 0])  # the unknown remote class predicts nothing


def test_model_association_counts_the_labels_of_learned_samples():
    rng = np.random.default_rng(5)
    model = RTILE([two_d(), Subspace("softness", [[0, 2], [0, 2]])])
    # terrain X looks like A and feels soft or hard in equal parts (like runs B and D)
    for look, feel, n in [([0.0, 0.0], [0.2, 0.2], 18), ([0.0, 0.0], [1.2, 1.2], 18), ([0.6, -0.4], [1.2, 1.2], 12)]:
        model.learn({"appearance": terrain(rng, look, 0.02, n), "softness": terrain(rng, feel, 0.02, n)})
    N = model.association("softness")
    r, lo = model.labels_["appearance"], model.labels_["softness"]
    for i in range(N.shape[0]):
        for j in range(N.shape[1]):
            assert N[i, j] == np.sum((r == i) & (lo == j))
    np.testing.assert_allclose(model.p_local_given_remote("softness")[1], [0, 0.5, 0.5])
    np.testing.assert_allclose(model.p_local_given_remote("softness")[2], [0, 0, 1])


@pytest.fixture
def learned():
    rng = np.random.default_rng(6)
    model = RTILE([two_d(), Subspace("softness", [[0, 2], [0, 2]])])
    model.learn({"appearance": terrain(rng, [0.0, 0.0], 0.02, 20), "softness": terrain(rng, [0.3, 0.4], 0.02, 20)})
    model.learn({"appearance": terrain(rng, [0.5, -0.5], 0.02, 20), "softness": terrain(rng, [1.0, 1.1], 0.02, 20)})
    model.learn({"appearance": terrain(rng, [0.5, -0.5], 0.02, 10), "softness": terrain(rng, [1.6, 1.6], 0.02, 10)})
    return model


def test_eq7_is_the_double_sum_and_eq10_its_peaked_limit(learned):
    m = learned
    loc = m.subspaces["softness"]
    Fr = np.array([[0.0, 0.0], [0.5, -0.5], [0.25, -0.25]])  # the last is between the two looks
    Fl = np.array([[0.3, 0.4], [1.0, 1.1], [1.6, 1.6], [0.7, 0.7]])
    post = m.remote.posterior(Fr)
    P = m.p_local_given_remote("softness")
    like_l = np.exp(loc.log_likelihood(Fl))
    explicit = np.zeros((len(Fr), len(Fl)))
    for i in range(len(Fr)):
        for kr in range(P.shape[0]):
            for kl in range(P.shape[1]):
                explicit[i] += post[i, kr] * P[kr, kl] * like_l[:, kl]
    got = mixture_density(m.local_weights(Fr, "softness", "exact"), loc, Fl)
    np.testing.assert_allclose(got, explicit, rtol=1e-12)
    # well inside a class the posterior is peaked and Eq. (10) approximates Eq. (7); what is
    # left is the small posterior of the unknown class 0 times its uniform density
    peaked = mixture_density(m.local_weights(Fr[:2], "softness", "peaked"), loc, Fl)
    np.testing.assert_allclose(peaked, got[:2], rtol=1e-3, atol=1e-3)
    assert np.abs(peaked - got[:2]).max() > 0  # but it is an approximation


def test_most_probable_and_pessimistic_predictions(learned):
    m = learned
    soft = m.subspaces["softness"]
    pred = m.predict(np.array([[0.0, 0.0], [0.5, -0.5], [-0.9, 0.9]]), "softness", method="peaked")
    np.testing.assert_allclose(pred[0], soft.classes[0].mean, atol=1e-6)  # one local class: its mean
    np.testing.assert_allclose(pred[1], soft.classes[1].mean, atol=1e-3)  # the heavier of two (20 vs 10)
    assert np.isnan(pred[2]).all()  # unknown appearance: nothing to predict
    worst = m.predict(np.array([[0.5, -0.5]]), "softness", method="pessimistic", metric=lambda F: F.sum(axis=1))
    np.testing.assert_allclose(worst[0], soft.classes[2].mean)
    with pytest.raises(DataError, match="metric"):
        m.predict(np.array([[0.5, -0.5]]), "softness", method="pessimistic")


def test_adding_a_subspace_leaves_learned_ones_untouched(learned):
    before = [(k.n, k.mean.copy()) for k in learned.remote.classes]
    learned.add_subspace(Subspace("bumpiness", [[0, 0.05]]))
    assert [(k.n, list(k.mean)) for k in learned.remote.classes] == [(n, list(mu)) for n, mu in before]
    assert (learned.labels_["bumpiness"] == -1).all()
    rng = np.random.default_rng(7)
    learned.learn({"appearance": terrain(rng, [0.0, 0.0], 0.02, 6), "softness": terrain(rng, [0.3, 0.4], 0.02, 6),
                   "bumpiness": terrain(rng, [0.01], 0.001, 6)})
    assert learned.association("bumpiness").sum() == 6


def test_bad_inputs_are_data_errors():
    with pytest.raises(DataError, match="bounds"):
        Subspace("x", [[1.0, 0.0]])
    s = two_d()
    with pytest.raises(DataError, match="2 features"):
        s.classify(np.ones((3, 3)))
    with pytest.raises(DataError, match="NaN"):
        s.classify(np.array([[np.nan, 0.0]]))
    with pytest.raises(DataError, match="exactly one remote"):
        RTILE([Subspace("softness", [[0, 1]])])
    m = RTILE([two_d(), Subspace("softness", [[0, 2], [0, 2]])])
    with pytest.raises(DataError, match="same number"):
        m.learn({"appearance": np.zeros((3, 2)), "softness": np.zeros((2, 2))})
    with pytest.raises(DataError, match="not a local"):
        m.association("appearance")


def test_learning_grid_forms_samples_as_in_sec_3_4():
    assert CELL_SIZE == pytest.approx(0.422)
    g = LearningGrid("appearance", ("softness",))
    g.add_remote([[0, 0], [1, 0], [2, 0]], [[0.1, 0.2], [0.3, 0.4], [0.5, 0.6]], [10, 30, 10])
    g.add_remote([[1, 0]], [[0.7, 0.8]], [10])  # a second view: pixel-weighted mean
    np.testing.assert_allclose(g.remote_features((1, 0)), [0.4, 0.5])
    # one wheel moving along x: stays in cells 0, 1, 2 end when it enters the next cell
    ended = []
    for t, x in enumerate(np.arange(0.05, 1.33, 0.05)):
        ended += g.wheel_update(np.array([[x, 0.1]]), t)
    assert [e[1] for e in ended] == [(0, 0), (1, 0), (2, 0)]
    for _w, cell, t0, t1 in ended:
        g.add_local(cell, "softness", [float(cell[0]), float(t1 - t0)])
    g.add_local((7, 7), "softness", [9.0, 9.0])  # felt but never seen: no sample
    cells, s = g.harvest(position=(1.3, 0.1), heading=0.0, behind=0.5)
    assert [tuple(c) for c in cells] == [(0, 0), (1, 0)]  # cell 2 is not yet 0.5 m behind
    np.testing.assert_allclose(s["appearance"], [[0.1, 0.2], [0.4, 0.5]])
    np.testing.assert_allclose(s["softness"][:, 0], [0.0, 1.0])
    cells, _ = g.harvest()
    assert [tuple(c) for c in cells] == [(2, 0)]
