"""Protocols of the TRAL paper's Sec. V on a :class:`~convexterrain.TerrainDataset`.

Two protocols, seven methods (LfD, SMAL, NoChar and the four TRAL variants of Sec. V-B), plus the
reference regressors of :mod:`.tral_reference` (not in the paper):

* familiar terrains (Sec. V-C, Table I, Fig. 4): train and test on all five terrains, the
  runs of each terrain dealt to ``n_folds`` folds, so no run is in training and test and
  every fold tests every terrain;
* unfamiliar terrains (Sec. V-D, Table II, Fig. 5): one fold per terrain, trained on the
  other terrains' runs and tested on all runs of the held-out one.

Choices the paper does not make, fixed here for every method alike:

* feature scaling: every feature column is standardised with the mean and standard
  deviation of the fold's training rows, and columns that are linear combinations of the
  others on those rows are dropped (:class:`FeaturePrep`). The raw features differ in scale
  by orders of magnitude (LBP histograms ~1e-2, IMU ~1), which would otherwise decide both
  the fit and the modality importances of Fig. 6;
* hyper-parameters: the paper's values where it gives them (TRAL's λ of Sec. V-B), else the
  grid point of :data:`GRIDS` with the smallest mean per-run RMSE of ground velocity in a
  2-fold validation over the *training* runs of the fold (grouped by run, stratified by
  terrain); the test runs are never seen;
* metrics: RMSE and error ratio of the ground velocity (first control) per test run
  (:mod:`convexterrain.metrics`); tables give mean (± standard deviation) over runs.
  All methods are fitted on both controls (linear and angular velocity).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
from sklearn.model_selection import StratifiedGroupKFold

from ..baselines.lfd import LfD
from ..baselines.nochar import NoChar
from ..baselines.smal import SMAL
from ..data import TerrainDataset
from ..errors import DataError
from ..estimators import TRAL, VARIANTS
from ..metrics import per_run_scores
from ..tral.problem import TRALProblem
from ..verification import certify_partial_problem
from .tral_paper import METHODS
from .tral_reference import GRIDS as REFERENCE_GRIDS
from .tral_reference import ORACLES, REFERENCE_METHODS, make_reference

#: Hyper-parameter grids of the baselines, searched by validation on training runs only.
#: Two points each: the full run shares two cores with other work and fits every grid
#: point INNER_FOLDS times per fold. SMAL's perception weight is fixed at λ = 10 (Eq. 3 on
#: raw sums of squares, n ≈ 3000), its window chosen.
GRIDS: dict[str, list[dict]] = {
    "NoChar": [{"C": C} for C in (0.1, 1.0)],
    "LfD": [{"n_components": k, "n_pca": p} for k, p in ((4, 10), (10, 20))],
    "SMAL": [{"window": w, "lam": 10.0} for w in (1, 10)],
    **REFERENCE_GRIDS,  # the reference regressors' (not in the paper; tral_reference.py)
}

#: Table row name -> TRAL variant name of :data:`convexterrain.VARIANTS`.
TRAL_ROWS = {"lambda12=0": "lambda12=0", "lambda1=0": "lambda1=0", "lambda2=0": "lambda2=0", "TRAL": "tral"}

GROUND_VELOCITY = 0  # column of Y scored by the paper ("RMSE on ground velocity")
INNER_FOLDS = 2


@dataclass(frozen=True)
class TRALConfig:
    """How every TRAL fit of a reproduction is solved (recorded in the manifest).

    ``max_iter`` and ``time_limit`` are a budget; each fit's status and certificate say
    where it stopped. With the default intercept (a constant feature, docs/mathematics.md
    §10) every fit of the full run stopped by itself well inside 300 iterations and was
    certified; on the centred form F keeps decreasing while ‖U‖ grows (§9) and only the
    budget stops a fit.
    """

    solver: str = "mm"
    max_iter: int = 300
    time_limit: float | None = None
    tol: float = 1e-8
    certify: bool = True
    cert_rtol: float = 1e-6


@dataclass
class Split:
    """One outer fold: boolean masks over the dataset's rows."""

    protocol: str
    fold: int
    train: np.ndarray
    test: np.ndarray
    held_out: str = ""


@dataclass
class FoldResult:
    """Everything measured on one fold: per-run scores, per-fit records, importances."""

    runs: list[dict] = field(default_factory=list)
    fits: list[dict] = field(default_factory=list)
    importance: list[dict] = field(default_factory=list)


# ----------------------------------------------------------------------------- splits
def familiar_splits(ds: TerrainDataset, n_folds: int = 5, seed: int = 0) -> list[Split]:
    """Run-disjoint folds over all terrains: each terrain's runs, shuffled, are dealt to the folds."""
    if n_folds < 2:
        raise DataError(f"n_folds must be at least 2, got {n_folds}")
    rng = np.random.default_rng(seed)
    fold_of_run: dict[int, int] = {}
    for t in range(len(ds.terrain_names)):
        runs = np.unique(ds.run_ids[ds.terrain == t])
        if runs.size < n_folds:
            raise DataError(f"terrain '{ds.terrain_names[t]}' has {runs.size} runs, fewer than n_folds = {n_folds}")
        for k, r in enumerate(rng.permutation(runs)):
            fold_of_run[int(r)] = k % n_folds
    folds = np.array([fold_of_run[int(r)] for r in ds.run_ids])
    return [Split("familiar", k, folds != k, folds == k) for k in range(n_folds)]


def unfamiliar_splits(ds: TerrainDataset) -> list[Split]:
    """Leave one terrain out: train on the others, test on every run of the held-out one."""
    return [Split("unfamiliar", t, ds.terrain != t, ds.terrain == t, held_out=name)
            for t, name in enumerate(ds.terrain_names)]


def check_split(ds: TerrainDataset, split: Split) -> None:
    """Raise unless the split is leak-free: no test run in training; unfamiliar: no held-out terrain."""
    train_runs = set(np.unique(ds.run_ids[split.train]).tolist())
    test_runs = set(np.unique(ds.run_ids[split.test]).tolist())
    if train_runs & test_runs:
        raise DataError(f"{split.protocol} fold {split.fold}: runs {sorted(train_runs & test_runs)} in train and test")
    if split.held_out:
        t = ds.terrain_names.index(split.held_out)
        if np.any(ds.terrain[split.train] == t):
            raise DataError(f"unfamiliar fold {split.fold}: held-out terrain '{split.held_out}' in training")


# ---------------------------------------------------------------------------- scaling
class FeaturePrep:
    """Standardisation and removal of redundant columns, fitted on a fold's training rows.

    1. Every column is standardised with the training mean and standard deviation.
    2. Columns that are (numerically) linear combinations of other columns on the training
       rows are dropped, by a rank-revealing (column-pivoted) QR with relative tolerance
       ``rtol`` on the standardised training matrix: constant columns, and one bin of every
       histogram modality whose bins sum to one (LBP, colour). They carry no information the
       kept columns lack (every linear prediction is still available), but they make
       G = XᵀX singular, which slows every solver and voids the strong-convexity bound of
       the certificates. Modality sizes shrink accordingly (``sizes``).
    """

    def __init__(self, X: np.ndarray, modality_sizes: tuple[int, ...], rtol: float = 1e-6) -> None:
        self.mean_ = X.mean(axis=0)
        std = X.std(axis=0)
        # A constant column would divide by zero; it is centred only, then dropped by the QR.
        self.scale_ = np.where(std > 0, std, 1.0)
        Xs = (X - self.mean_) / self.scale_
        _, R, piv = scipy.linalg.qr(Xs, mode="economic", pivoting=True)
        diag = np.abs(np.diag(R))
        rank = int(np.sum(diag > rtol * diag[0])) if diag.size and diag[0] > 0 else 0
        self.keep_ = np.sort(piv[:rank])
        owner = np.repeat(np.arange(len(modality_sizes)), modality_sizes)
        counts = np.bincount(owner[self.keep_], minlength=len(modality_sizes))
        if np.any(counts == 0):
            raise DataError(f"modality {int(np.flatnonzero(counts == 0)[0])} has no informative column on the "
                            "training rows (all constant or redundant)")
        self.sizes = tuple(int(k) for k in counts)

    def transform(self, X: np.ndarray) -> np.ndarray:
        return ((X - self.mean_) / self.scale_)[:, self.keep_]


# ---------------------------------------------------------------------------- methods
def make_estimator(method: str, params: dict, cfg: TRALConfig) -> object:
    """A fresh estimator for a table row with the given hyper-parameters."""
    if method in TRAL_ROWS:
        lam1, lam2 = VARIANTS[TRAL_ROWS[method]]
        return TRAL(lam1=lam1, lam2=lam2, solver=cfg.solver, max_iter=cfg.max_iter, time_limit=cfg.time_limit,
                    tol=cfg.tol, **params)
    if method in REFERENCE_METHODS:
        return make_reference(method, params, GROUND_VELOCITY)
    return {"NoChar": NoChar, "LfD": LfD, "SMAL": SMAL}[method](**params)


def fit_predict(est: object, Xtr: np.ndarray, Ytr: np.ndarray, ttr: np.ndarray, runs_tr: np.ndarray,
                sizes: tuple[int, ...], Xte: np.ndarray, runs_te: np.ndarray,
                terrain_te: np.ndarray | None = None) -> tuple[np.ndarray, float, float]:
    """Fit and predict; SMAL also gets the run ids (its windows and HMM follow each run), an
    oracle the true terrain of the test rows (``terrain_te``).

    Returns the predictions, the training time and the prediction time per test sample (s).
    """
    t0 = time.perf_counter()
    if isinstance(est, SMAL):
        est.fit(Xtr, Ytr, ttr, sizes, run_ids=runs_tr)
    else:
        est.fit(Xtr, Ytr, ttr, sizes)
    t1 = time.perf_counter()
    if isinstance(est, SMAL):
        pred = est.predict(Xte, run_ids=runs_te)
    else:
        pred = est.predict(Xte) if terrain_te is None else est.predict(Xte, terrain=terrain_te)
    t2 = time.perf_counter()
    return pred, t1 - t0, (t2 - t1) / Xte.shape[0]


def mean_run_rmse(y: np.ndarray, pred: np.ndarray, runs: np.ndarray) -> float:
    return float(np.mean([s[0] for s in per_run_scores(y, pred, runs).values()]))


def select_params(method: str, Xtr: np.ndarray, Ytr: np.ndarray, ttr: np.ndarray, runs_tr: np.ndarray,
                  sizes: tuple[int, ...], cfg: TRALConfig, seed: int = 0) -> tuple[dict, list[dict]]:
    """The grid point with the smallest validation RMSE on the training runs (module docstring).

    Returns the chosen parameters and the validation score of every grid point.
    """
    grid = GRIDS.get(method, [{}])
    if len(grid) == 1:
        return dict(grid[0]), []
    cv = StratifiedGroupKFold(n_splits=INNER_FOLDS, shuffle=True, random_state=seed)
    inner = list(cv.split(Xtr, ttr, groups=runs_tr))
    scores = []
    for params in grid:
        vals = []
        for a, b in inner:
            est = make_estimator(method, params, cfg)
            pred, _, _ = fit_predict(est, Xtr[a], Ytr[a], ttr[a], runs_tr[a], sizes, Xtr[b], runs_tr[b])
            vals.append(mean_run_rmse(Ytr[b, GROUND_VELOCITY], pred[:, GROUND_VELOCITY], runs_tr[b]))
        scores.append({"params": params, "validation_rmse": float(np.mean(vals))})
    best = min(range(len(grid)), key=lambda i: scores[i]["validation_rmse"])
    return dict(grid[best]), scores


def tral_record(est: TRAL, Xtr: np.ndarray, Ytr: np.ndarray, ttr: np.ndarray, cfg: TRALConfig) -> dict:
    """Solver, objective, iterations, status and the partial-optimality certificate of a TRAL fit.

    The certificate is computed on the problem the estimator solved: Eq. (4) on the
    training data under the estimator's own intercept treatment (``TRAL.problem_arrays``).
    """
    res = est.result_
    rec = {"solver": res.solver, "objective": res.objective, "n_iter": res.n_iter, "status": res.status,
           "converged": res.converged, "solver_time_s": res.wall_time, "certified": "not checked"}
    if cfg.certify:
        V, U, psizes = est.problem_solution()
        problem = TRALProblem.from_arrays(*est.problem_arrays(Xtr, Ytr, ttr), psizes, est.lam1, est.lam2)
        rep = certify_partial_problem(problem, V, U, rtol=cfg.cert_rtol)
        rec.update({"certified": "yes" if rep.ok else "NOT certified",
                    "v_step_relative_bound": rep.figures["v_step_relative"],
                    "u_step_relative_bound": rep.figures["u_step_relative"]})
    return rec


def run_fold(ds: TerrainDataset, split: Split, methods: tuple[str, ...], cfg: TRALConfig, seed: int = 0,
             on_method: Callable[[str], None] | None = None) -> FoldResult:
    """Fit every method on the fold's training runs and score it on its test runs."""
    check_split(ds, split)
    prep = FeaturePrep(ds.X[split.train], ds.modality_sizes)
    Xtr, Xte = prep.transform(ds.X[split.train]), prep.transform(ds.X[split.test])
    Ytr, Yte = ds.Y[split.train], ds.Y[split.test]
    ttr, tte = ds.terrain[split.train], ds.terrain[split.test]
    runs_tr, runs_te = ds.run_ids[split.train], ds.run_ids[split.test]
    sizes = prep.sizes
    terrain_of_run = {int(r): ds.terrain_names[int(t)] for r, t in zip(runs_te, tte)}
    out = FoldResult()
    key = {"protocol": split.protocol, "fold": split.fold, "held_out": split.held_out}
    for method in methods:
        if method not in METHODS + REFERENCE_METHODS:
            raise DataError(f"unknown method {method!r}; choose from {', '.join(METHODS + REFERENCE_METHODS)}")
        params, validation = select_params(method, Xtr, Ytr, ttr, runs_tr, sizes, cfg, seed)
        est = make_estimator(method, params, cfg)
        pred, train_time, predict_time = fit_predict(est, Xtr, Ytr, ttr, runs_tr, sizes, Xte, runs_te,
                                                     tte if method in ORACLES else None)
        scores = per_run_scores(Yte[:, GROUND_VELOCITY], pred[:, GROUND_VELOCITY], runs_te)
        for run, (r, er) in scores.items():
            out.runs.append({**key, "method": method, "run": run, "terrain": terrain_of_run[run],
                             "rmse": r, "er_percent": 100.0 * er})
        fit = {**key, "method": method, "params": params, "validation": validation, "train_time_s": train_time,
               "predict_time_per_sample_s": predict_time, "n_train": int(split.train.sum()),
               "n_test": int(split.test.sum())}
        if method in TRAL_ROWS:
            fit.update(tral_record(est, Xtr, Ytr, ttr, cfg))
            imp = est.modality_importance_
            for j, name in enumerate(ds.modality_names):
                out.importance.append({**key, "method": method, "modality": name,
                                       "terrain": float(imp["terrain"][j]), "behavior": float(imp["behavior"][j])})
        out.fits.append(fit)
        if on_method is not None:
            on_method(method)
    return out


def iter_splits(ds: TerrainDataset, n_folds: int, seed: int, unfamiliar_folds: int | None = None) -> Iterator[Split]:
    """Familiar folds, then unfamiliar folds (the first ``unfamiliar_folds`` terrains; all when None)."""
    yield from familiar_splits(ds, n_folds, seed)
    yield from unfamiliar_splits(ds)[:unfamiliar_folds]
