"""The ``TRAL`` estimator, scikit-learn style, above the model and the solvers.

Intercept (docs/mathematics.md §2, §10). Eq. (4) has no bias. With ``fit_intercept=True``
(default, the ``"bias"`` treatment of :mod:`convexterrain.tral.intercept`) a constant
feature is appended to X as its own one-feature modality, Z stays one-hot and Y raw: the
terrain scores are ``ẑ = V_ᵀx + intercept_`` and the controls ``ŷ = U_ᵀẑ``. This F has a
minimiser whenever some point lies below the level L_∞ of §10 and λ1 > 0 or X has full
column rank; the fit records the
certificate in ``existence_`` and warns when it does not hold. ``fit_intercept="centre"``
is the earlier treatment (centre X, Z, Y and add the means back), whose F has in general
no minimiser (§9: F falls while ‖U‖ grows); it warns. ``fit_intercept=False`` uses the
data as given. The solvers are unchanged: every treatment is a transformation of the data.
"""

from __future__ import annotations

import math
import os
import queue
import warnings
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from scipy.linalg.blas import dgemv as _gemv
from scipy.linalg.blas import sgemv as _sgemv
from sklearn.base import BaseEstimator
from threadpoolctl import threadpool_limits

from ._validation import (
    as_float_matrix,
    check_magnitude,
    check_modality_sizes,
    check_numeric_dtype,
    check_rows,
    encode_terrain,
)
from .errors import DataError
from .solvers import Fast, Solver, SolverResult, make_solver
from .solvers.fast import path_entry
from .solvers.fast_vstep import VStepState
from .tral.existence import Existence, existence_certificate
from .tral.intercept import INTERCEPT_MODES, intercept_data, with_bias
from .tral.objective import check_lambdas
from .tral.penalties import ANorm, RNorm
from .tral.problem import TRALProblem


class ExistenceWarning(UserWarning):
    """The fitted problem is not certified to have a minimiser (docs/mathematics.md §9, §10)."""

#: The four variants of Sec. V-B, by name: (λ1, λ2). The paper's prose swaps which λ
#: serves classification and which behaviour; the equations are followed (docs/mathematics.md §2):
#: λ1 weighs the R-norm (terrain), λ2 the A-norm (behaviour).
VARIANTS: dict[str, tuple[float, float]] = {
    "lambda12=0": (0.0, 0.0),
    "lambda1=0": (0.0, 0.1),
    "lambda2=0": (0.1, 0.0),
    "tral": (0.1, 0.1),
}


class TRAL(BaseEstimator):
    """Joint terrain representation and apprenticeship learning (Eq. 4).

    A scikit-learn estimator (``BaseEstimator``: ``get_params``, ``set_params``, ``clone``
    and the repr come from there), whose ``fit`` takes the terrain labels beside the
    controls: ``fit(X, Y, terrain)``.

    Parameters
    ----------
    lam1 : float, default 0.1
        Weight of the R-norm ‖V‖_R (Eq. 2), modality sparsity for terrain classification.
    lam2 : float, default 0.1
        Weight of the A-norm ‖VU‖_A (Eq. 5), modality sparsity for behaviour.
    solver : {"mm", "paper", "alternating", "fast"} or a Solver, default "mm"
        ``mm`` is the corrected monotone algorithm, ``paper`` Algorithm 1 as printed,
        ``alternating`` exact conic block steps; ``fast`` exact zero blocks and a
        certified stop (``tol`` is then the relative duality gap of both block steps).
        The strings are shorthands of the solver classes of :mod:`convexterrain.solvers`
        (``MM(linear_solver="pcg")``, ``Alternating(conic="scs")``, ...), which may be
        given instead; ``tol``, ``max_iter`` and ``time_limit`` below apply to either.
    tol : float, default 1e-8
        Relative change of F at which the solver stops.
    max_iter : int, default 500
    time_limit : float or None
        Wall-time limit of the solve, seconds.
    fit_intercept : {True, False, "bias", "centre", "none"}, default True
        True (= ``"bias"``): a constant feature as a one-feature modality, Z one-hot, Y raw.
        ``"centre"``: centre X, Z, Y (no minimiser in general; warns, docs/mathematics.md §9).
        False (= ``"none"``): no intercept (module docstring).
    solver_options : dict or None
        Extra options for a solver given by name (e.g. ``{"eps": 1e-8}`` for mm/paper,
        ``{"conic": "scs"}`` for alternating); with a Solver object, its constructor's.
    modality_sizes : sequence of int or None
        Sizes d_1..d_m of the feature modalities, summing to d (as ``groups`` of skglm's
        ``GroupLasso``). May instead be given to :meth:`fit` (the earlier signature).
    n_jobs : int or None, default None
        Threads for :meth:`predict`, :meth:`decision_function` and :meth:`predict_terrain` on
        many frames with ``dtype=np.float32`` (scikit-learn's convention: None is 1, -1 every
        CPU, -2 all but one; float64 arithmetic stays on one thread, where two were measured
        slower). The threads share the frames chunk by chunk; the results are the same bytes
        as with one thread. The fit does not use it.

    Attributes
    ----------
    V_ : (d, c) representation weights.  U_ : (c, r) apprenticeship weights.
    intercept_ : (c,) intercept of the terrain scores (``"bias"``), or z̄ − x̄ᵀV_ (``"centre"``), or 0.
    objective_ : F(V, U) of Eq. (4) on the data the problem is posed on (with the constant
        feature for ``"bias"``, centred for ``"centre"``).
    existence_ : :class:`~convexterrain.tral.existence.Existence` at the fitted point.
    history_ : F at the start and after every iteration.
    n_iter_, converged_ : iterations done and whether ``tol`` was reached.
    modality_importance_ : {"terrain": (m,), "behavior": (m,)}, each summing to 1 (docs/mathematics.md §8),
        over the m feature modalities (the intercept is not one).
    classes_ : terrain labels in column order of V_.
    result_ : the full :class:`~convexterrain.solvers.SolverResult`.
    """

    def __init__(
        self,
        lam1: float = 0.1,
        lam2: float = 0.1,
        solver: str | Solver = "mm",
        tol: float = 1e-8,
        max_iter: int = 500,
        time_limit: float | None = None,
        fit_intercept: bool | str = True,
        solver_options: dict | None = None,
        modality_sizes: Sequence[int] | None = None,
        n_jobs: int | None = None,
    ) -> None:
        self.lam1 = lam1
        self.lam2 = lam2
        self.solver = solver
        self.tol = tol
        self.max_iter = max_iter
        self.time_limit = time_limit
        self.fit_intercept = fit_intercept
        self.solver_options = solver_options
        self.modality_sizes = modality_sizes
        self.n_jobs = n_jobs

    # ------------------------------------------------------------- sklearn API
    @classmethod
    def variant(cls, name: str, **params: object) -> TRAL:
        """One of the four variants of Sec. V-B by name: see :data:`VARIANTS`."""
        if name not in VARIANTS:
            raise ValueError(f"unknown variant {name!r}; choose one of {', '.join(VARIANTS)}")
        lam1, lam2 = VARIANTS[name]
        return cls(lam1=lam1, lam2=lam2, **params)

    # --------------------------------------------------------------------- fit
    def fit(self, X: object, Y: object, terrain: object, modality_sizes: Sequence[int] | None = None) -> TRAL:
        """Fit V and U by minimising Eq. (4).

        Parameters
        ----------
        X : (n, d) features.  Y : (n, r) or (n,) expert controls.
        terrain : (n,) labels (integers, booleans or strings, mapped to ``classes_``) or (n, c) one-hot.
        modality_sizes : d_1..d_m, summing to d; default the constructor's ``modality_sizes``.
        """
        solver = self._solver()  # an unknown solver or a bad option fails before any work
        problem = self._prepare(X, Y, terrain, modality_sizes)
        return self._set_fitted(solver.solve(problem, *self._start()), problem)

    def _start(self) -> tuple[object, object]:
        """A start point given as ``solver_options={"V0": ..., "U0": ...}`` (default: none)."""
        opts = self.solver_options or {}
        return opts.get("V0"), opts.get("U0")

    def _solver(self) -> Solver:
        """The solver object, with the estimator's tol, max_iter and time_limit."""
        shared = {"tol": self.tol, "max_iter": self.max_iter, "time_limit": self.time_limit}
        options = {k: v for k, v in (self.solver_options or {}).items() if k not in ("V0", "U0")}
        if isinstance(self.solver, Solver):
            if options:
                raise ValueError("solver_options is for a solver given by name; pass the options to the Solver object")
            return self.solver.replace(**shared)
        return make_solver(self.solver, **shared, **options)

    def _modality_sizes(self, modality_sizes: Sequence[int] | None) -> Sequence[int]:
        if modality_sizes is None:
            if self.modality_sizes is None:
                raise DataError("modality_sizes is missing: give it to the constructor, TRAL(modality_sizes=...), "
                                "or to fit")
            return self.modality_sizes
        if self.modality_sizes is not None and tuple(modality_sizes) != tuple(self.modality_sizes):
            raise DataError(f"modality_sizes {list(modality_sizes)} given to fit differ from the constructor's "
                            f"{list(self.modality_sizes)}")
        return modality_sizes

    def _prepare(self, X: object, Y: object, terrain: object, modality_sizes: Sequence[int] | None) -> TRALProblem:
        """Validate, set ``classes_``, the means and the sizes, and pose Eq. (4) at (lam1, lam2)
        under the intercept treatment (docs/mathematics.md §10). The one validation of a fit:
        the solvers trust the problem."""
        X = as_float_matrix(X, "X")
        check_magnitude(X, "X")  # before the constant feature is appended, which would hide a bad scale
        n, d = X.shape
        Y = as_float_matrix(Y, "Y", allow_1d=True)
        check_rows(Y, n, "Y")
        check_magnitude(Y, "Y")
        sizes = check_modality_sizes(self._modality_sizes(modality_sizes), d)
        # scikit-learn's label rule (any integers, booleans or strings; classes_ sorted):
        # _validation.encode_labels.
        Z, self.classes_ = encode_terrain(terrain, n)
        if Z.shape[1] < 2:
            raise DataError("terrain has a single class; TRAL needs at least two terrain types")
        mode = self._intercept_mode()
        # The means are what "centre" adds back at prediction; zero for the other treatments.
        self.x_mean_, self.y_mean_, self.z_mean_ = (
            (X.mean(axis=0), Y.mean(axis=0), Z.mean(axis=0)) if mode == "centre"
            else (np.zeros(d), np.zeros(Y.shape[1]), np.zeros(Z.shape[1])))
        self.n_features_in_, self.modality_sizes_ = d, sizes
        Xp, Yp, Zp, psizes = intercept_data(X, Y, Z, sizes, mode)
        # Validated above (the constant feature and the centring keep X finite and in range).
        return TRALProblem.from_arrays(Xp, Yp, Zp, psizes, self.lam1, self.lam2, validated=True)

    def _set_fitted(self, res: SolverResult, problem: TRALProblem) -> TRAL:
        """Learned attributes from a solver result on ``problem`` (as posed by :meth:`_prepare`)."""
        d, mode = self.n_features_in_, self._intercept_mode()
        self.result_ = res
        self.V_, self.U_ = res.V[:d], res.U
        if mode == "bias":
            self.intercept_ = res.V[d].copy()
        elif mode == "centre":
            self.intercept_ = self.z_mean_ - self.x_mean_ @ self.V_
        else:
            self.intercept_ = np.zeros(res.V.shape[1])
        self.objective_, self.history_ = res.objective, list(res.history)
        self.n_iter_, self.converged_ = res.n_iter, res.converged
        self.modality_importance_ = modality_importance(self.V_, res.U, self.modality_sizes_)
        self.existence_: Existence = existence_certificate(problem, res.objective)
        # stacklevel 3: the user's fit / path call.
        if mode == "centre":
            warnings.warn("fit_intercept='centre' centres Z, so Eq. (4) has in general no minimiser: F decreases while "
                          "||U|| grows (docs/mathematics.md §9); predictions use V U, U_ alone is not meaningful. "
                          "The default fit_intercept=True (a constant feature) has one (§10).", ExistenceWarning,
                          stacklevel=3)
        elif not self.existence_.minimiser_exists:
            warnings.warn(self.existence_.summary(), ExistenceWarning, stacklevel=3)
        self._readout()  # the fused weights of predict / decision_function, built once per fit
        return self

    def path(
        self, X: object, Y: object, terrain: object, modality_sizes: Sequence[int] | None = None,
        lams: Sequence[tuple[float, float]] = (),
    ) -> list[SolverResult]:
        """Fit Eq. (4) at every (λ1, λ2) of ``lams`` in the given order, each warm-started
        at the previous solution, on data compressed once.

        With ``solver="fast"`` the factorisation of G is computed once for the whole path
        and every result carries its duality-gap ``certificate``; without a start given in
        ``solver_options``, the first point is entered from (0, 0), the exact solution above
        the grid (:func:`~convexterrain.solvers.fast.path_entry`); where the support must change
        between points, the solver predicts it from the zero conditions at its warm Newton step's
        point (:func:`~convexterrain.solvers.fast_joint.predict_support`), its gaps deciding. Order the grid
        from large to small λ (the usual path direction: solutions grow from zero). The estimator ends
        fitted at the last point; every point's full result is returned.
        """
        pairs = [(float(a), float(b)) for a, b in lams]
        if not pairs:
            raise DataError("lams is empty: give at least one (lam1, lam2) pair")
        solver = self._solver()
        base = self._prepare(X, Y, terrain, modality_sizes)
        if isinstance(solver, Fast) and solver.state is None:
            solver = solver.replace(state=VStepState.build(base.data.gram, base.modality_sizes))
        results: list[SolverResult] = []
        for lam1, lam2 in pairs:
            check_lambdas(lam1, lam2)
            problem = TRALProblem(base.data, base.modality_sizes, lam1, lam2)
            warm = (results[-1].V, results[-1].U) if results else self._start()
            if isinstance(solver, Fast) and all(x is None for x in warm):
                # The first point is entered from (0, 0), the exact solution above the grid (fast.path_entry).
                warm = path_entry(problem, solver.state)
            results.append(solver.solve(problem, *warm))
        self.lam1, self.lam2 = pairs[-1]
        self._set_fitted(results[-1], problem)
        return results

    def _intercept_mode(self) -> str:
        fi = self.fit_intercept
        if isinstance(fi, bool | np.bool_):
            return "bias" if fi else "none"
        if fi in INTERCEPT_MODES:
            return fi
        raise ValueError(f"fit_intercept must be True, False, 'bias', 'centre' or 'none', got {fi!r}")

    def problem_arrays(self, X: object, Y: object, terrain: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(X, Y, Z) as the fitted Eq. (4) sees them, so ``objective_`` can be recomputed from data."""
        X = self._check_fitted_x(X)
        Y = as_float_matrix(Y, "Y", allow_1d=True)
        Z, classes = encode_terrain(terrain, X.shape[0])
        if classes.shape != self.classes_.shape or np.any(classes != self.classes_):
            raise DataError(f"terrain has classes {list(classes)}, the model was fitted with {list(self.classes_)}")
        mode = self._intercept_mode()
        if mode == "bias":
            return with_bias(X, self.modality_sizes_)[0], Y, Z
        return X - self.x_mean_, Y - self.y_mean_, Z - self.z_mean_

    def problem_solution(self) -> tuple[np.ndarray, np.ndarray, tuple[int, ...]]:
        """(V, U, modality_sizes) of the fitted Eq. (4), matching :meth:`problem_arrays`.

        With the default intercept V carries the constant feature's row (``intercept_``) as a
        one-feature modality of its own (docs/mathematics.md §10).
        """
        if not hasattr(self, "V_"):
            raise DataError("this TRAL instance is not fitted yet; call fit first")
        if self._intercept_mode() == "bias":
            return np.vstack([self.V_, self.intercept_]), self.U_, (*self.modality_sizes_, 1)
        return self.V_, self.U_, tuple(self.modality_sizes_)

    # ----------------------------------------------------------------- predict
    def _check_fitted_x(self, X: object) -> np.ndarray:
        if not hasattr(self, "V_"):
            raise DataError("this TRAL instance is not fitted yet; call fit first")
        X = as_float_matrix(X, "X", allow_1d=False)
        if X.shape[1] != self.n_features_in_:
            raise DataError(f"X has {X.shape[1]} features but the model was fitted with {self.n_features_in_}")
        return X

    def _readout(self) -> _Readout:
        """The fused read-out of the fitted attributes, rebuilt when one of them is reassigned
        (a refit, a model file load, a ``set_params(fit_intercept=...)``). Attributes changed
        in place (``est.V_[0] = 1``) are not seen: assign new arrays instead."""
        if not hasattr(self, "V_"):
            raise DataError("this TRAL instance is not fitted yet; call fit first")
        mode = self._intercept_mode()
        cached = self.__dict__.get("_readout_cache")
        # Identity, not equality: one comparison per attribute, a few hundred ns per call.
        if (cached is None or cached.mode != mode or cached.V is not self.V_ or cached.U is not self.U_
                or cached.intercept is not self.intercept_ or cached.x_mean is not self.x_mean_
                or cached.y_mean is not self.y_mean_):
            cached = self._readout_cache = _Readout(self.V_, self.U_, self.intercept_, self.x_mean_, self.y_mean_,
                                                    mode)
        return cached

    def _threads(self) -> int:
        """``n_jobs`` as a number of threads (scikit-learn's convention, as joblib's ``effective_n_jobs``)."""
        n_jobs = self.n_jobs
        if n_jobs is None:
            return 1
        if isinstance(n_jobs, bool) or not isinstance(n_jobs, (int, np.integer)) or n_jobs == 0:
            raise ValueError(f"n_jobs must be None or a non-zero integer, got {n_jobs!r}")
        return int(n_jobs) if n_jobs > 0 else max(1, (os.cpu_count() or 1) + 1 + int(n_jobs))

    def predict(self, X: object, *, dtype: object = np.float64) -> np.ndarray:
        """Controls ``ŷ = Uᵀ(Vᵀx + b)`` (Eq. 6 with the intercept): (n, r) for frames X (n, d),
        (r,) for one frame x (d,).

        For ``"centre"`` this is ``(x − x̄)ᵀVU + ȳ`` (the means of the centred problem). One
        product with the precomputed VU (:class:`_Readout`); float32 frames and memmaps are
        read as they are, block by block, never copied whole.

        Parameters
        ----------
        X : array of shape (n, d) or (d,)
            Frames, or one frame.
        dtype : {np.float64, np.float32}, default np.float64
            Arithmetic and result type. ``np.float32`` is opt-in: the read-out is rounded to
            float32 once and each block of frames goes through one sgemm, which halves what is
            read for float32 frames. Each output then differs from the float64 one by at most
            ``γ_{d+3} (Σ_l |w_l x_l| + |b|)`` with ``γ_k = k u / (1 − k u)``, ``u = 2⁻²⁴``
            (w, b: its row of the float64 read-out; :class:`_Readout` states the bound in full).
        """
        return self._readout().apply(X, "controls", self.n_features_in_, dtype, self._threads())

    def decision_function(self, X: object, *, dtype: object = np.float64) -> np.ndarray:
        """Terrain scores ``Vᵀx`` plus the intercept: (n, c), or (c,) for one frame (d,);
        ``dtype`` as in :meth:`predict`."""
        return self._readout().apply(X, "scores", self.n_features_in_, dtype, self._threads())

    def predict_terrain(self, X: object, *, dtype: object = np.float64) -> np.ndarray:
        """Terrain label of the largest score: (n,), or one label for one frame (d,).

        With ``dtype=np.float32`` a label can differ from float64's only where the float64
        scores of the two best classes are closer than the sum of their bounds (:meth:`predict`).
        """
        return self.classes_[self._readout().apply(X, "terrain", self.n_features_in_, dtype, self._threads())]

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
    sizes = tuple(modality_sizes)
    terrain = RNorm(sizes).block_norms(V).sum(axis=1)
    behavior = ANorm(sizes).block_norms(V, U)

    def normalise(a: np.ndarray) -> np.ndarray:
        s = a.sum()
        return a / s if s > 0 else np.full_like(a, np.nan)

    return {"terrain": normalise(terrain), "behavior": normalise(behavior)}


#: Bytes of frames per block of batch prediction, in the arithmetic's type: a block (widened
#: or narrowed into a reused buffer when the frames' type differs) stays in the L2 cache while
#: its product runs. 512 KiB is 131 float64 or 262 float32 rows at d = 500; at d = 500, blocks
#: of 1024-4096 float64 rows were 1.3-1.8x slower than 128.
PREDICT_BLOCK_BYTES = 2**19
#: At most this many outputs (rows × outputs per frame) per block. OpenBLAS (0.3.31, AVX-512
#: kernels) multiplies the frames without packing them only when rows × outputs ≤ 1200 and
#: rows × outputs × d ≤ 10⁶ (its small-matrix kernel for ``W @ blockᵀ``); above that, 10⁶
#: frames at d = 500 took up to 4x longer (one BLAS thread, float32, 6 outputs: 0.22 s for
#: 128-row blocks, 0.91 s for 256). Other BLAS builds are merely not helped by the cap.
PREDICT_BLOCK_OUTPUTS = 1152
#: Rows whose outputs are collected before the bias, the finite check and the copy into the
#: result: one numpy call of each per 2¹⁴ rows instead of per block (a block is ~100-400
#: rows, and those calls were ~10 % of a float32 batch), in a buffer of a few hundred KiB.
PREDICT_CHUNK_ROWS = 2**14

_PRECISIONS = {np.dtype(np.float64): False, np.dtype(np.float32): True}  # dtype -> single precision?


class _Readout:
    """Controls, terrain scores and a finite check in one matrix (the fitted model at prediction).

    ``WT`` (r + 1 + c, d) stacks (VU)ᵀ, a row of ones and Vᵀ, ``bias`` the matching
    offsets, so that ``WT x + bias`` is [ŷ; Σx; ẑ]. Controls use rows 0..r, scores rows
    r..r+c: each is a contiguous slice whose product also gives Σ_l x_l. That sum is NaN or
    ±inf whenever x holds a NaN or an inf (its weights are ones, so no BLAS can skip them as
    zeros, which a zeroed modality's rows of V would allow), so checking the few outputs
    replaces a pass of ``np.isfinite`` over the frames; only a chunk that fails is examined
    again, to name the problem. The product is ``W @ blockᵀ`` per block of frames
    (:data:`PREDICT_BLOCK_BYTES`, :data:`PREDICT_BLOCK_OUTPUTS`), written straight into a
    chunk buffer (:data:`PREDICT_CHUNK_ROWS`): a short-and-wide GEMM, which OpenBLAS ran
    within 1.2-1.6x of one numpy pass over the frames, where ``X @ W`` with 3-8 columns was
    1.4-2x slower (one BLAS thread; bench.py's prediction section has the rows).

    Single precision (``dtype=np.float32``). ``WT`` and ``bias`` are rounded to float32 once
    (on first use), each block of frames is read as float32 (float64 frames are rounded into
    a reused buffer) and multiplied by one sgemm; the bias is added in float32. Error bound,
    for each output j of each frame x, against the exact ``y_j = Σ_l w_jl x_l + b_j`` of the
    float64 read-out (w, b) and with u = 2⁻²⁴, γ_k = k u / (1 − k u) (Higham, *Accuracy and
    Stability of Numerical Algorithms*, §3.1, Lemma 3.3)::

        |ŷ_j − y_j| ≤ γ_{d+3} (Σ_l |w_jl| |x_l| + |b_j|) + 2⁻¹⁴⁹ (Σ_l (|w_jl| + |x_l|) + d + 1).

    Each of the d terms carries the rounding of w_jl and of x_l to float32 and of their
    product, and the d − 1 additions of the sum (in whatever order and blocking the BLAS
    uses; an FMA only removes roundings) plus the bias addition round it at most d more
    times: d + 3 factors (1 + δ), |δ| ≤ u; b_j carries two. The second term is gradual
    underflow (a weight, frame entry or product below 2⁻¹²⁶ is rounded to a multiple of
    2⁻¹⁴⁹; subnormal sums are exact); it is below 10⁻⁴⁴ for any sensible model. Relative
    to |x|·|w| this is about (d + 3)·6e-8: 3e-5 at d = 500. The float64 default has the same
    bound with u = 2⁻⁵³.
    """

    __slots__ = ("WT", "bias", "parts", "parts32", "r", "c", "mode", "V", "U", "intercept", "x_mean", "y_mean")

    def __init__(self, V: np.ndarray, U: np.ndarray, intercept: np.ndarray, x_mean: np.ndarray, y_mean: np.ndarray,
                 mode: str) -> None:
        (d, c), r = V.shape, U.shape[1]
        W_y = V @ U
        # "centre": ŷ = (x − x̄)VU + ȳ; otherwise ŷ = (xV + b)U.
        b_y = y_mean - x_mean @ W_y if mode == "centre" else intercept @ U
        self.WT = np.empty((r + 1 + c, d))
        self.WT[:r], self.WT[r], self.WT[r + 1 :] = W_y.T, 1.0, V.T
        self.bias = np.concatenate([b_y, [0.0], intercept])
        self.r, self.c, self.mode = r, c, mode
        self.parts = self._split(self.WT, self.bias)
        self.parts32: dict[str, tuple[np.ndarray, np.ndarray, slice]] | None = None  # built on first float32 use
        self.V, self.U, self.intercept, self.x_mean, self.y_mean = V, U, intercept, x_mean, y_mean

    def _split(self, WT: np.ndarray, bias: np.ndarray) -> dict[str, tuple[np.ndarray, np.ndarray, slice]]:
        """Per output: (rows of WT, their offsets, the outputs kept, i.e. without the Σx row)."""
        r = self.r
        rows = {"controls": slice(0, r + 1), "scores": slice(r, None)}
        keep = {"controls": slice(0, r), "scores": slice(1, None)}
        parts = {k: (WT[rows[k]], bias[rows[k]], keep[k]) for k in ("controls", "scores")}
        parts["terrain"] = parts["scores"]
        return parts

    def _single(self) -> dict[str, tuple[np.ndarray, np.ndarray, slice]]:
        if self.parts32 is None:
            with np.errstate(over="ignore"):
                WT, bias = self.WT.astype(np.float32), self.bias.astype(np.float32)
            if not (np.isfinite(WT).all() and np.isfinite(bias).all()):
                raise DataError("the model's weights exceed float32's range (3.4e38); predict with dtype=np.float64")
            self.parts32 = self._split(WT, bias)
        return self.parts32

    def apply(self, X: object, what: str, d: int, dtype: object = np.float64, threads: int = 1) -> np.ndarray:
        """``what`` ∈ {"controls", "scores", "terrain"} (class indices) for frames X (n, d) or
        one frame (d,), in ``dtype`` (float64 or float32) arithmetic, on up to ``threads`` threads."""
        try:
            single = _PRECISIONS[np.dtype(dtype)]
        except (TypeError, KeyError):
            raise ValueError(f"dtype must be np.float64 or np.float32, got {dtype!r}") from None
        X = _frames(X, d)
        W, b, keep = self._single()[what] if single else self.parts[what]
        if X.ndim == 1 or X.shape[0] == 1:
            # One frame: BLAS's gemv called directly computes W x + b in one call and, unlike
            # numpy's products, raises no floating-point warnings (inf · 0 or an overflow are
            # refused just below); np.errstate around a numpy product cost more than the product.
            x = X.reshape(-1)
            if x.dtype != W.dtype:
                with np.errstate(over="ignore"):  # float64 beyond float32's range: inf, refused below
                    x = x.astype(W.dtype)
            out = (_sgemv if single else _gemv)(1.0, W.T, x, beta=1.0, y=b, trans=1)
            # A Python list of the 3-8 outputs: np.isfinite(out).all() and np.argmax cost ~1-3 µs
            # each on so few values, 40 % of a one-frame prediction; this is ~0.4 µs.
            values = out.tolist()
            if not all(map(math.isfinite, values)):
                _refuse(X, 0, W.dtype)
            if what == "terrain":
                scores = values[keep]
                best = scores.index(max(scores))  # the first largest, as np.argmax
                return best if X.ndim == 1 else np.array([best])
            return out[keep] if X.ndim == 1 else out[None, keep]
        return _apply_blocks(X, W, b, keep, what == "terrain", threads)


def _apply_blocks(X: np.ndarray, W: np.ndarray, b: np.ndarray, keep: slice, terrain: bool,
                  threads: int = 1) -> np.ndarray:
    """``W @ blockᵀ + b`` over X's rows, in W's type, the Σx row checked per chunk, on up to
    ``threads`` threads (numpy's products release the GIL), each with its own buffers."""
    (n, d), m = X.shape, W.shape[0]
    step = max(1, min(PREDICT_BLOCK_BYTES // (W.itemsize * d), PREDICT_BLOCK_OUTPUTS // m, 10**6 // (m * d)))
    chunk = step * max(1, PREDICT_CHUNK_ROWS // step)
    result = np.empty(n, dtype=np.intp) if terrain else np.empty((n, m - 1), dtype=W.dtype)
    # Below two chunks per thread the threads' start-up costs more than the work it shares. In
    # float64 two threads were slower than one (10⁶ frames, d = 500: 0.51 s against 0.37 s, the
    # products alone too, where float32 went from 0.206 s to 0.177 s), so only float32 is threaded.
    threads = max(1, min(threads, n // (2 * chunk))) if W.dtype == np.float32 else 1
    if threads == 1:
        bufs = _ChunkBuffers(X, W, step, chunk)
        for a in range(0, n, chunk):
            _apply_chunk(X, W, b, keep, result, a, step, chunk, bufs)
        return result
    # Chunks are handed out in order from one queue rather than cut into one fixed range per
    # thread, so that a thread whose core is busy takes fewer chunks instead of finishing last:
    # with fixed halves, two threads took 0.43 s against one thread's 0.33 s while the other
    # core was loaded (10⁶ float32 frames, d = 500).
    todo: queue.SimpleQueue[int] = queue.SimpleQueue()
    for a in range(0, n, chunk):
        todo.put(a)
    failed: dict[int, DataError] = {}

    def work() -> None:
        bufs = _ChunkBuffers(X, W, step, chunk)
        while not failed:
            try:
                a = todo.get_nowait()
            except queue.Empty:
                return
            try:
                _apply_chunk(X, W, b, keep, result, a, step, chunk, bufs)
            except DataError as exc:
                failed[a] = exc
    # One BLAS thread per worker: workers each calling a multi-threaded BLAS oversubscribe the
    # cores (the blocks are too small for BLAS threads to pay anyway, PREDICT_BLOCK_OUTPUTS).
    with threadpool_limits(1, user_api="blas"), ThreadPoolExecutor(threads) as pool:
        for future in [pool.submit(work) for _ in range(threads)]:
            future.result()
    if failed:
        # Every chunk before a failed one was handed out before it and finished, so the
        # first failed chunk holds the first bad row.
        raise failed[min(failed)]
    return result


class _ChunkBuffers:
    """One worker's buffers: the chunk's outputs, and the frames of a block converted to W's
    type (numpy's mixed-type product converted each block into a fresh array, 2-8x slower)."""

    __slots__ = ("out", "conv")

    def __init__(self, X: np.ndarray, W: np.ndarray, step: int, chunk: int) -> None:
        n, d = X.shape
        self.out = np.empty((W.shape[0], min(chunk, n)), dtype=W.dtype)
        self.conv = np.empty((min(step, n), d), dtype=W.dtype) if X.dtype != W.dtype else None


def _apply_chunk(X: np.ndarray, W: np.ndarray, b: np.ndarray, keep: slice, result: np.ndarray, a: int, step: int,
                 chunk: int, bufs: _ChunkBuffers) -> None:
    """Rows ``a:a + chunk`` of :func:`_apply_blocks` into ``result``, block by block."""
    rows = min(chunk, X.shape[0] - a)
    buf, conv = bufs.out, bufs.conv
    # inf · 0 and overflows are refused with a DataError below, not also warned about. Here,
    # not around the caller: numpy's error state is per thread (a context variable).
    with np.errstate(over="ignore", invalid="ignore"):
        for j in range(0, rows, step):
            block = X[a + j : a + j + step]
            if conv is not None:
                np.copyto(conv[: len(block)], block)
                block = conv[: len(block)]
            np.matmul(W, block.T, out=buf[:, j : j + len(block)])
        out = buf[:, :rows]
        out += b[:, None]
    if not np.isfinite(out).all():
        _refuse(X[a : a + rows], a, W.dtype)
    if result.ndim == 1:
        _first_argmax(out[keep], result[a : a + rows])
    else:
        np.copyto(result[a : a + rows], out[keep].T)


def _first_argmax(S: np.ndarray, out: np.ndarray) -> None:
    """``out[:] = np.argmax(S, axis=0)`` for finite scores S (c, m) with few rows c, twice as
    fast: np.argmax along the first axis ran at ~30 ns per column (a strided inner loop of c
    values), the column maxima, one comparison and c − 1 masked writes stream over rows.
    Ties go to the first class, as np.argmax's."""
    top = S.max(axis=0)
    out[:] = S.shape[0] - 1
    for k in range(S.shape[0] - 2, -1, -1):  # downwards: the smallest tied k is written last
        np.putmask(out, S[k] == top, k)


def _frames(X: object, d: int) -> np.ndarray:
    """Frames as a float array (n, d) or one frame (d,), without copying float32 / float64
    input and without the finite check (done on the outputs, :class:`_Readout`)."""
    if isinstance(X, np.ndarray) and X.dtype.char in "fd":  # float32, float64 (either byte order)
        X = np.asarray(X)  # a memmap or a matrix as a plain view, no copy
    else:
        check_numeric_dtype(X, "X")  # strings, complex, dates, sparse: the general rule and its messages
        try:
            X = np.asarray(X, dtype=np.float64)
        except (TypeError, ValueError, OverflowError) as exc:
            raise DataError(f"X must be numeric, got {type(X).__name__}: {exc}") from None
    if X.ndim not in (1, 2):
        raise DataError(f"X must be one frame (d,) or frames (n, d), got shape {X.shape}")
    if X.size == 0:
        raise DataError(f"X is empty (shape {X.shape})")
    if X.shape[-1] != d:
        one = " (a 1-D X is one frame)" if X.ndim == 1 else ""
        raise DataError(f"X has {X.shape[-1]} features but the model was fitted with {d}{one}")
    return X


def _refuse(block: np.ndarray, first_row: int, dtype: np.dtype) -> None:
    """Name what made a block's outputs non-finite: NaN / inf frames, or an overflow of ``dtype``."""
    finite = np.isfinite(block)
    if not finite.all():
        rows = np.flatnonzero(~finite.all(axis=-1)) if block.ndim == 2 else np.zeros(1, int)
        where = f" (first in row {first_row + int(rows[0])})" if block.ndim == 2 else ""
        raise DataError(f"X contains {int(finite.size - np.count_nonzero(finite))} NaN or Inf value(s){where}")
    hint = "" if dtype == np.float64 else " or predict with dtype=np.float64"
    raise DataError(f"X has entries so large that the predictions overflow {np.dtype(dtype).name}; rescale it as the "
                    f"training features were{hint}")
