"""Model files (``convexterrain.model/1``, :mod:`convexterrain.model_io`) of the baselines.

Importing this module registers, under their class names:

============================ ============================================================== ==============
estimator                    arrays in the ``.npz``                                          ``fitted`` JSON
============================ ============================================================== ==============
``NoChar`` (TRAL paper [54]) ``coef`` (c', d), ``intercept`` (c',) of the logistic            ``n_features_in_``
                             regression, ``classes_`` (c,), ``controls_`` (c, r)
``LfD`` (TRAL paper [59])    ``pca_components`` (k, d), ``pca_mean`` (d,), mixture             ``n_features_in_``
                             ``weights`` (K,), ``means`` (K, k + r), ``covariances``
                             (K, k + r, k + r)
``SMAL`` (TRAL paper [14])   ``V_`` (d, c), ``x_mean_`` (d,), ``z_mean_``, ``initial_``,        ``beta_``,
                             ``prior_`` (c,), ``transition_`` (c, c), ``controls_`` (c, r),     ``modality_sizes_``,
                             ``classes_`` (c,)                                                  ``n_features_in_``
``PositiveNaiveBayes``,      ``positive``, ``unlabelled`` (M, |V|): the word counts            ``n_words_``,
``ElkanNoto`` (PU paper)     C(f, PD_m), C(f, UD_m) of each terrain model m (Sec. IV-D)         ``assignments_``
============================ ============================================================== ==============

(c' = 1 for a two-terrain NoChar, c otherwise.) The scikit-learn objects inside NoChar and
LfD are rebuilt from these arrays, never unpickled; every array is checked on load (shapes
against each other, finite, probabilities that are probabilities, covariances positive
definite), so a damaged file is a :class:`~convexterrain.DataError` naming the problem.
"""

from __future__ import annotations

import numpy as np

from .baselines.lfd import LfD
from .baselines.nochar import NoChar
from .baselines.pu import ElkanNoto, PositiveNaiveBayes
from .baselines.pu.terrain_models import TerrainModel
from .baselines.smal import SMAL
from .model_io import ModelSpec, register_model


def _int(value: object, what: str) -> int | str:
    """``value`` as a positive int, or a message."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        return f"{what} must be a positive integer, got {value!r}"
    return value


def _shapes(arrays: dict[str, np.ndarray], expected: dict[str, tuple[int, ...]]) -> str | None:
    for name, shape in expected.items():
        if arrays[name].shape != shape:
            return f"{name} has shape {arrays[name].shape}, expected {shape}"
    return None


def _labels(classes: np.ndarray) -> str | None:
    if classes.dtype.kind not in "iu" or classes.ndim != 1 or np.unique(classes).size != classes.size:
        return f"classes_ must be distinct integer labels, got {classes.dtype} {classes.shape}"
    return None


def _distribution(p: np.ndarray, name: str) -> str | None:
    if p.dtype.kind != "f" or np.any(p <= 0) or not np.allclose(p.sum(axis=-1), 1.0, atol=1e-9):
        return f"{name} must hold positive probabilities summing to 1"
    return None


# ---------------------------------------------------------------------- NoChar
def _pack_nochar(est: NoChar) -> dict[str, np.ndarray]:
    lr = est.classifier_
    return {"coef": lr.coef_, "intercept": lr.intercept_, "classes_": est.classes_, "controls_": est.controls_}


def _unpack_nochar(est: NoChar, a: dict[str, np.ndarray]) -> str | None:
    from sklearn.linear_model import LogisticRegression

    d = _int(est.n_features_in_, "n_features_in_")
    if isinstance(d, str):
        return d
    if a["controls_"].ndim != 2 or a["classes_"].ndim != 1:
        return "controls_ must be (c, r) and classes_ (c,)"
    c, r = a["controls_"].shape
    rows = 1 if c == 2 else c  # scikit-learn keeps one row of coefficients for two classes
    problem = _labels(a["classes_"]) or _shapes(a, {"classes_": (c,), "coef": (rows, d), "intercept": (rows,)})
    if problem or c < 2:
        return problem or "a NoChar needs at least two terrains"
    lr = LogisticRegression(C=est.C, max_iter=est.max_iter)
    lr.coef_, lr.intercept_ = a["coef"].astype(float), a["intercept"].astype(float)
    lr.classes_ = np.arange(c)  # NoChar fits its classifier on the codes 0..c-1 of classes_
    lr.n_features_in_ = d
    est.classifier_, est.classes_, est.controls_ = lr, a["classes_"], a["controls_"].astype(float)
    return None


# ---------------------------------------------------------------------- LfD
def _pack_lfd(est: LfD) -> dict[str, np.ndarray]:
    return {"pca_components": est.pca_.components_, "pca_mean": est.pca_.mean_, "weights": est.mixture_.weights_,
            "means": est.mixture_.means_, "covariances": est.mixture_.covariances_}


def _unpack_lfd(est: LfD, a: dict[str, np.ndarray]) -> str | None:
    from sklearn.decomposition import PCA
    from sklearn.mixture import GaussianMixture

    d = _int(est.n_features_in_, "n_features_in_")
    if isinstance(d, str):
        return d
    comp, means = a["pca_components"], a["means"]
    if comp.ndim != 2 or means.ndim != 2:
        return "pca_components and means must be matrices"
    (k, _), (K, kr) = comp.shape, means.shape
    problem = (_shapes(a, {"pca_components": (k, d), "pca_mean": (d,), "weights": (K,),
                           "covariances": (K, kr, kr)}) or _distribution(a["weights"].astype(float), "weights"))
    if problem or not 0 < k < kr:
        return problem or f"the mixture's dimension {kr} must exceed the {k} principal components"
    cov = a["covariances"].astype(float)
    if not np.allclose(cov, cov.transpose(0, 2, 1), rtol=1e-10, atol=0):
        return "covariances are not symmetric"
    if np.any(np.linalg.eigvalsh(cov) <= 0):
        return "covariances are not positive definite"
    pca = PCA(n_components=k)
    pca.components_, pca.mean_ = comp.astype(float), a["pca_mean"].astype(float)
    pca.n_components_, pca.n_features_in_ = k, d
    mix = GaussianMixture(K, covariance_type="full", reg_covar=est.reg_covar, random_state=est.random_state)
    mix.weights_, mix.means_, mix.covariances_ = a["weights"].astype(float), means.astype(float), cov
    est.pca_, est.mixture_ = pca, mix
    est._condition(k)
    return None


# ---------------------------------------------------------------------- SMAL
SMAL_ARRAYS = ("V_", "x_mean_", "z_mean_", "initial_", "prior_", "transition_", "controls_", "classes_")


def _check_smal(est: SMAL) -> str | None:
    d = _int(est.n_features_in_, "n_features_in_")
    if isinstance(d, str):
        return d
    try:
        sizes = tuple(int(s) for s in est.modality_sizes_)
        beta = float(est.beta_)
    except (TypeError, ValueError):
        return "modality_sizes_ must be integers and beta_ a number"
    if sum(sizes) != d or min(sizes, default=0) < 1:
        return f"modality_sizes_ {sizes} do not partition d = {d} features"
    if not (np.isfinite(beta) and beta > 0):
        return f"beta_ must be a positive number, got {beta!r}"
    a = {name: getattr(est, name) for name in SMAL_ARRAYS}
    if a["V_"].ndim != 2 or a["controls_"].ndim != 2:
        return "V_ and controls_ must be matrices"
    c = a["V_"].shape[1]
    problem = _labels(a["classes_"]) or _shapes(a, {
        "V_": (d, c), "x_mean_": (d,), "z_mean_": (c,), "initial_": (c,), "prior_": (c,), "transition_": (c, c),
        "controls_": (c, a["controls_"].shape[1]), "classes_": (c,)})
    for name in ("initial_", "prior_", "transition_"):
        problem = problem or _distribution(a[name], name)
    if problem is None:
        est.modality_sizes_, est.beta_ = sizes, beta
    return problem


# ---------------------------------------------------------------------- PU learners
def _pack_pu(est) -> dict[str, np.ndarray]:
    return {"positive": np.stack([m.positive for m in est.models_]),
            "unlabelled": np.stack([m.unlabelled for m in est.models_])}


def _unpack_pu(est, a: dict[str, np.ndarray]) -> str | None:
    V = _int(est.n_words_, "n_words_")
    if isinstance(V, str):
        return V
    pos, unl = a["positive"], a["unlabelled"]
    if pos.ndim != 2 or pos.shape[0] < 1:
        return f"positive must be (M, |V|) counts of at least one terrain model, got {pos.shape}"
    M = pos.shape[0]
    problem = _shapes(a, {"positive": (M, V), "unlabelled": (M, V)})
    if problem:
        return problem
    if np.any(pos < 0) or np.any(unl < 0):
        return "word counts must be non-negative"
    assignments = est.assignments_
    if not isinstance(assignments, list) or not all(type(k) is int and 0 <= k < M for k in assignments):
        return f"assignments_ must be a list of terrain-model indices in [0, {M})"
    est.models_ = [TerrainModel(p, u) for p, u in zip(pos, unl)]
    est._invalidate()
    return None


def _register() -> None:
    fitted = ("n_features_in_",)
    register_model("NoChar", ModelSpec(NoChar, ("coef", "intercept", "classes_", "controls_"), fitted,
                                       pack=_pack_nochar, unpack=_unpack_nochar))
    register_model("LfD", ModelSpec(LfD, ("pca_components", "pca_mean", "weights", "means", "covariances"), fitted,
                                    pack=_pack_lfd, unpack=_unpack_lfd))
    register_model("SMAL", ModelSpec(SMAL, SMAL_ARRAYS, ("beta_", "modality_sizes_", "n_features_in_"),
                                     check=_check_smal))
    for cls in (PositiveNaiveBayes, ElkanNoto):
        register_model(cls.__name__, ModelSpec(cls, ("positive", "unlabelled"), ("n_words_", "assignments_"),
                                               pack=_pack_pu, unpack=_unpack_pu))


_register()
