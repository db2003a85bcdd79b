"""Optimality certificates for the convex TRAL steps (docs/mathematics.md §7).

A certificate is a *proven* upper bound on the suboptimality of a point for one convex
step: the V-step min_V F(V, U), the U-step min_U F(V, U) and Eq. (3). It is computed in
floating point and includes an allowance for that arithmetic, so that it is never below
the true gap F(point) − inf F of the float data given (docs/mathematics.md §7, "in
floating point").

Duality gap (Fenchel). For any S with h(V') ≥ ⟨S, V'⟩ for all V' (h = λ1 R + λ2 A, Eqs. 2
and 5; :mod:`.dual` builds such S from the point) and any split of the directions of the
design into curved ones C and flat ones T (:mod:`.quadratic`),

    F_U(V) − inf F_U ≤ [h(V) − ⟨S_C, V⟩] + excess_C + Σ_T ρ² / m + κ_T,

excess_C = Σ_C (2 s ρ + σ)²/(4 s² m) is the exact excess of the quadratic q + ⟨S_C, ·⟩ over
its infimum on C, Σ_T ρ²/m bounds the decrease of q along T (no division by s; or
2 (s_T + err) ‖ρ_T‖ R when the penalty confines the sublevel set to radius R), and κ_T
bounds −⟨S_T, V'⟩ over the sublevel set {F_U ≤ F_U(V)}: there h(V') ≤ ρ_h := F_U(V) −
min q ≤ h(V) + min(q(V) − cz − cy, ‖R_M M^{-1/2}‖²), and S_T = A_T + Γ_T Uᵀ gives
−⟨S_T, V'⟩ ≤ ρ_h · max(a/λ1, b/λ2) with a, b the largest block norms of A_T, Γ_T. When a direction is flat (its
singular value is below the factorisation's backward error) and S has weight on it that no
penalty pays for, the bound is infinite and ``reason`` names the direction's modality and
size. With λ = 0, S = 0 and the bound is always finite. The U-step is the same with the
design AV and M = I, searched only along range(Vᵀ) (F depends on U only through VU), where
the A-norm confines the sublevel set whenever the exact rank of V is known (:meth:`UStepCertifier._radius`);
Eq. (3) separates over the columns of V.

Strong convexity. F_U is μ-strongly convex with μ = 2 λ_min(G)(1 + λ_min(UUᵀ)); for the
exact subgradient g, F_U(V) − min F_U ≤ ‖g‖²/(2μ), infinite unless every direction is
certified curved. Reported because it is the textbook bound and shows how loose it is.

Units. Before anything is computed the step is rescaled exactly, by powers of two, to
X/β and (Y, Z)/α (V → βV/α, λ → λ/(αβ), F → F/α²): the problem is the same (docs/
mathematics.md §7), nothing overflows, and ``ok`` is invariant under these rescalings.
``ok`` means ``bound ≤ rtol · |F| + atol`` with ``atol = 0`` unless given: no hidden floor.
A non-finite objective (F overflows at the point) gives ``ok = False`` with a reason.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .._validation import as_float_matrix
from ..tral.groups import modality_slices
from ..tral.norms import ANorm, RNorm
from ..tral.objective import objective_terms
from ..tral.stats import LeastSquaresData, check_arrays
from .accurate import residual
from .dual import u_step_dual, v_step_dual
from .inputs import as_block, least_squares_data, sizes_and_lambdas
from .quadratic import EPS, SAFETY, Spectral, SplitBound, pow2, split_bound
from .reports import Report, fmt

DEFAULT_RTOL = 1e-6
# Relative block-norm levels below which a block is *treated* as zero when building dual
# candidates; each candidate is feasible, so trying several only tightens the bound.
THRESHOLDS = (0.0, 1e-10, 1e-8, 1e-6, 1e-4)


@dataclass
class CertificateReport(Report):
    """Certificate for one convex step.

    Attributes
    ----------
    step : "v_step", "u_step" or "representation" (Eq. 3).
    bound : proven upper bound on F(point) − inf F of this step (absolute, Eq. 4 scale).
    bound_duality_gap, bound_subgradient : the two bounds (``inf`` when not available).
    objective : the step's objective at the point (see the function docs for its constant).
    lower_bound : objective − bound, a certified lower bound on the step's infimum.
    rtol, atol, tolerance : ``ok`` means ``bound <= tolerance = rtol · |objective| + atol``.
    mu : strong-convexity modulus (0 unless every direction has certified curvature).
    singular : whether some direction of the step's design has no certified curvature.
    per_column : for Eq. (3), the bound of each column's group lasso (they sum to ``bound``).
    reason : why the bound is infinite or the objective not finite ("" otherwise).
    terms : the parts of the duality-gap bound (:class:`~.quadratic.SplitBound`).
    """

    step: str = ""
    bound: float = float("inf")
    bound_duality_gap: float = float("inf")
    bound_subgradient: float = float("inf")
    objective: float = float("nan")
    lower_bound: float = float("-inf")
    rtol: float = DEFAULT_RTOL
    atol: float = 0.0
    tolerance: float = 0.0
    mu: float = 0.0
    singular: bool = False
    per_column: list = field(default_factory=list)
    reason: str = ""
    terms: dict = field(default_factory=dict)

    @property
    def relative_bound(self) -> float:
        return self.bound / abs(self.objective) if self.objective else float("inf") if self.bound else 0.0


def _ratio(a: float, lam: float) -> float:
    if a <= 0:
        return 0.0
    return a / lam if lam > 0 else float("inf")


def _gamma(*dims: int) -> float:
    """Norm-wise rounding constant of products and sums over the given dimensions."""
    return SAFETY * float(sum(dims)) * EPS


def _finish(step: str, F: float, dual: float, sub: float, rtol: float, atol: float, mu: float, singular: bool,
            best: str, terms: SplitBound | None, reason: str = "", per_column: list | None = None
            ) -> CertificateReport:
    bound = min(dual, sub)
    if not np.isfinite(F):
        bound, dual, sub = float("inf"), float("inf"), float("inf")
        reason = reason or "the objective is not finite in double precision at this point (overflow)"
    tol = rtol * abs(F) + atol if np.isfinite(F) else 0.0
    ok = bool(np.isfinite(bound) and bound <= tol)
    rel = bound / abs(F) if F else (float("inf") if bound else 0.0)
    summary = (
        f"{step}: F = {fmt(F)}, certified F - inf F <= {fmt(bound)} "
        f"(relative {fmt(rel)}; duality gap {fmt(dual)}, strong-convexity "
        f"{fmt(sub)}{', some directions flat' if singular else ''}); tolerance {rtol:g}*|F|"
        f"{f' + {atol:g}' if atol else ''} = {fmt(tol)}" + (f"; {reason}" if reason else "")
    )
    tdict = {} if terms is None else {k: getattr(terms, k) for k in terms.__dataclass_fields__}
    figures = {
        "bound": bound, "relative_bound": rel, "bound_duality_gap": dual,
        "bound_subgradient": sub, "objective": F, "lower_bound": F - bound, "rtol": rtol, "atol": atol,
        "tolerance": tol, "mu": mu, "singular": singular, "dual_candidate": best, "reason": reason, "terms": tdict,
    }
    if per_column:
        figures["per_column"] = per_column
    return CertificateReport(
        name=f"certificate[{step}]", ok=ok, summary=summary, figures=figures, step=step, bound=bound,
        bound_duality_gap=dual, bound_subgradient=sub, objective=F, lower_bound=F - bound, rtol=rtol, atol=atol,
        tolerance=tol, mu=mu, singular=singular, per_column=list(per_column or []), reason=reason, terms=tdict,
    )


def _scaled(data: LeastSquaresData, alpha: float, beta: float) -> LeastSquaresData:
    """The same least-squares data with X/β and (Y, Z)/α (exact for powers of two)."""
    return LeastSquaresData(data.A / beta, data.Bz / alpha, data.By / alpha, data.cz / alpha**2,
                            data.cy / alpha**2, data.n_samples, data.form)


def _data_scales(data: LeastSquaresData) -> tuple[float, float]:
    """(α, β): powers of two near the largest |Z|, |Y| entry and the largest |X| entry."""
    zy = max(float(np.abs(data.Bz).max(initial=0.0)), float(np.abs(data.By).max(initial=0.0)),
             np.sqrt(max(data.cz, data.cy, 0.0)))
    return pow2(zy), pow2(float(np.abs(data.A).max(initial=0.0)))


def _qr_error(data: LeastSquaresData, smax: float) -> float:
    """Backward error of the thin-QR compression (Householder QR, Higham Thm 19.4), 0 for raw data."""
    if data.form != "compressed":
        return 0.0
    return SAFETY * max(data.n_samples, data.d) * EPS * smax


def _smallest_nonzero_singular_value(V: np.ndarray) -> float:
    """A certified lower bound on the smallest non-zero singular value σ₊ of V, or 0.

    Exactly zero rows and columns of V are removed first (they change neither range(Vᵀ)
    nor the non-zero singular values); if every singular value of what remains is above
    the SVD's backward error, that matrix has full rank and σ₊ ≥ s_min − err. Otherwise the
    exact rank of V is not known from floating point and 0 is returned.
    """
    Vs = V[np.any(V != 0, axis=1)][:, np.any(V != 0, axis=0)]
    if Vs.size == 0:
        return 0.0
    spec = Spectral.of(Vs)
    return float(spec.s_low[-1])


def _modality_of(q: np.ndarray, sizes: Sequence[int]) -> int:
    return int(np.argmax([np.linalg.norm(q[g]) for g in modality_slices(sizes)]))


class VStepCertifier:
    """Certificates for min_V F(V, U) on fixed data; the SVD of A is computed once.

    Parameters
    ----------
    data : LeastSquaresData (raw or compressed; compressed is much cheaper).
    modality_sizes, lam1, lam2 : as in Eq. (4).
    measured : measure the backward error of the SVD on the design itself
        (:meth:`~.quadratic.Spectral.measure`) instead of modelling it. On raw data the design
        is X and nothing about the factorisation is modelled any more; on compressed data the
        thin QR's backward error is still the model (:func:`_qr_error`).
    """

    def __init__(self, data: LeastSquaresData, modality_sizes: Sequence[int], lam1: float, lam2: float,
                 measured: bool = False):
        self.data = data
        self.sizes = tuple(int(s) for s in modality_sizes)
        self.lam1, self.lam2 = float(lam1), float(lam2)
        self.alpha, self.beta = _data_scales(data)
        self.nd = _scaled(data, self.alpha, self.beta)  # the step in normalised units
        self.l1n, self.l2n = self.lam1 / (self.alpha * self.beta), self.lam2 / (self.alpha * self.beta)
        self._absA = np.abs(self.nd.A)
        try:
            raw = (Spectral.measure if measured else Spectral.of)(self.nd.A)
        except ValueError:  # entries beyond the range of the error-free products: the model, as before
            raw = Spectral.of(self.nd.A)
        self.spec = Spectral(raw.P, raw.s, raw.Qt, raw.p, raw.err + _qr_error(data, raw.smax), raw.basis_err,
                             raw.measured)
        # A natural size of V, ‖XᵀZ‖/‖X‖² (≤ the least-squares V's norm), in the caller's units:
        # zero-block thresholds are relative to it too, so a V that is tiny everywhere (large λ,
        # first-order solver) is not mistaken for one with all blocks "non-zero".
        smax = self.spec.smax
        v_n = float(np.linalg.norm(self.nd.A.T @ self.nd.Bz)) / smax / smax if smax > 0 else 0.0
        self.v_scale = max(v_n * self.alpha / self.beta, 1e-300)

    # --------------------------------------------------------------- helpers
    def _to_n(self, V: np.ndarray) -> np.ndarray:
        return V * (self.beta / self.alpha)

    def neg_gradient(self, V: np.ndarray, U: np.ndarray) -> np.ndarray:
        """−∇q(V) = −2 Aᵀ[(AV − Bz) + (AVU − By)Uᵀ] in the caller's units (residual form)."""
        return self._neg_gradient_n(self._to_n(V), U) * (self.alpha * self.beta)

    def _neg_gradient_n(self, Vn: np.ndarray, U: np.ndarray) -> np.ndarray:
        R_M = self._residual_n(Vn, U)
        if self.spec.measured:
            # Aᵀ R_M from error-free products: rounded once, not over the n terms of each entry. The
            # exactly flat directions q of X (Xq = 0 up to the data's own rounding) then see the
            # gradient's true, tiny, component instead of n·u·|X|ᵀ|R_M| of summation noise, and the
            # dual candidates built from it put no weight there (the κ term). Only the candidates'
            # quality depends on this: every candidate is feasible, and the bound is computed from
            # the residual's coordinates, not from this gradient.
            AtR, _ = residual(np.zeros((Vn.shape[0], R_M.shape[1])), -self.nd.A.T, R_M)
            return -2.0 * AtR
        return -2.0 * (self.nd.A.T @ R_M)

    def _residual_n(self, Vn: np.ndarray, U: np.ndarray) -> np.ndarray:
        AV = self.nd.A @ Vn
        return (AV - self.nd.Bz) + (AV @ U - self.nd.By) @ U.T

    def _kappa(self, dual, j: int, rho: float, cols: slice | None = None) -> tuple[float, str]:
        """κ ≥ −⟨S_T, V'⟩ on the sublevel set, S_T = S − (its part on the first j directions)."""
        spec, sizes = self.spec, self.sizes
        sl = slice(None) if cols is None else cols
        A_T = dual.A_part[:, sl] - spec.range_part(dual.A_part[:, sl], j)
        G_T = dual.Gamma - spec.range_part(dual.Gamma, j) if cols is None else np.zeros_like(dual.Gamma)
        if not (np.any(A_T) or np.any(G_T)):
            return 0.0, ""
        rn = RNorm(sizes)
        # The projections use the computed Qt; the exact projector differs by at most 2 e + e² (e = basis_err).
        w = 2.0 * spec.basis_err + spec.basis_err**2
        a = (float(rn.block_norms(A_T).max(initial=0.0)) + w * float(np.linalg.norm(dual.A_part[:, sl]))) * (
            1 + 4 * EPS)
        b = (float(max((np.linalg.norm(G_T[g]) for g in modality_slices(sizes)), default=0.0))
             + (w * float(np.linalg.norm(dual.Gamma)) if np.any(G_T) else 0.0)) * (1 + 4 * EPS)
        opts = [rho * max(_ratio(a, self.l1n), _ratio(b, self.l2n))]
        if cols is None and b > 0 and self.l1n > 0:
            # Or charge all of S_T to the R-norm ball.
            S_T = dual.S - spec.range_part(dual.S, j)
            opts.append(rho * _ratio((float(rn.block_norms(S_T).max(initial=0.0)) + w * float(np.linalg.norm(dual.S)))
                                     * (1 + 4 * EPS), self.l1n))
        kappa = min(opts)
        if np.isfinite(kappa):
            return kappa, ""
        return kappa, self._flat_reason(dual.S[:, sl], j)

    def _flat_reason(self, S: np.ndarray, j: int) -> str:
        spec = self.spec
        St = spec.Qt[j:] @ S
        if St.size and np.any(St):
            l = j + int(np.argmax(np.linalg.norm(St, axis=1)))
            q, sv = spec.Qt[l], float(spec.s[l])
            where = f"singular value {sv * self.beta:.3g} ({sv / spec.smax:.1e} relative)"
        else:  # the weight is on the structural null space (d > n)
            Sn = S - spec.range_part(S)
            q = Sn[:, int(np.argmax(np.linalg.norm(Sn, axis=0)))]
            where = "the null space of X"
        j_mod = _modality_of(q, self.sizes)
        return (f"a direction of the design mostly in modality {j_mod} ({where}) has no certified curvature, "
                f"and the dual candidate's weight on it is not paid for by a penalty (lam1 = {self.lam1:g}, "
                f"lam2 = {self.lam2:g})")

    def _rho_in_range(self, Vn: np.ndarray, U: np.ndarray, R_M: np.ndarray, W: np.ndarray, m: np.ndarray,
                      pen: float, rho: float) -> float:
        """A smaller ρ_h for raw data, from the part of the residual in the range of the design.

        On X itself R_M includes what no V can fit, so ‖R_M M^{-1/2}‖² is about F, not about the
        decrease q(V) − min q. For V' = V + Δ with X = X̃ + E (X̃ = P̂ diag(s) Q̂t, ‖E‖₂ ≤ err) and
        r = R_M M^{-1/2}: q(V) − q(V') = −2⟨r, XΔM^{1/2}⟩ − ‖XΔM^{1/2}‖² ≤ (‖P̂ᵀr‖ + ‖b‖)² + 2‖r‖‖b‖,
        b = EΔM^{1/2}, ‖b‖ ≤ err √m_max ‖Δ‖, and ‖Δ‖ ≤ ρ/λ1 + ‖V‖ on the sublevel set. So every
        valid ρ gives a valid ρ' = h(V) + that bound: iterated from the first one.
        """
        if self.l1n <= 0:
            return rho
        spec = self.spec
        r = (R_M @ W) / np.sqrt(m)[None, :]
        n_r = float(np.linalg.norm(r))
        # ‖P̂ᵀr‖ ≤ ‖Pᵀr‖ + basis_err ‖r‖, plus the rounding of Pᵀr (γ_n |P|ᵀ|r|), of R_M itself (m ≥ 1) and
        # of the c × c scaling by W, m (in g).
        g = _gamma(spec.P.shape[0], *Vn.shape, U.shape[1])
        dR = self._residual_error(Vn, U, R_M) * (1 + spec.basis_err)
        p_r = (float(np.linalg.norm(spec.P.T @ r)) * (1 + g) + (spec.basis_err + g) * n_r
               + _gamma(spec.P.shape[0]) * float(np.linalg.norm(np.abs(spec.P).T @ np.abs(r))) + dR)
        n_r = n_r * (1 + g) + dR
        e = spec.err * float(np.sqrt(m.max())) * (1 + g)
        nV = float(np.linalg.norm(Vn))
        for _ in range(5):
            b = e * (rho / self.l1n + nV)
            rho = min(rho, (pen + (p_r + b) ** 2 + 2.0 * n_r * b) * (1 + g))
        return rho

    def _residual_error(self, Vn: np.ndarray, U: np.ndarray, R_M: np.ndarray, sl: slice = slice(None)) -> float:
        """Rounding bound of the computed R_M (columns ``sl``), component-wise so that column
        scalings of X do not inflate it: γ (‖|A||V|(I + |U||U|ᵀ)‖ + ‖|Bz| + |By||U|ᵀ‖ + ‖R_M‖)."""
        g = _gamma(*Vn.shape, U.shape[1], self.spec.P.shape[0])
        aU = np.abs(U)
        absAV = self._absA @ np.abs(Vn)
        return g * (float(np.linalg.norm((absAV + absAV @ aU @ aU.T)[:, sl]))
                    + float(np.linalg.norm((np.abs(self.nd.Bz) + np.abs(self.nd.By) @ aU.T)[:, sl]))
                    + float(np.linalg.norm(R_M[:, sl])))

    def _bound(self, dual, Vn, U, W, m, R_M, pen, rho, q_val, cols: slice | None = None) -> SplitBound:
        """The duality-gap bound for one dual candidate (normalised units)."""
        spec = self.spec
        sl = slice(None) if cols is None else cols
        S = dual.S[:, sl]
        Rt = spec.P.T @ R_M[:, sl] @ W
        St = spec.Qt @ S @ W
        Vt = spec.Qt @ Vn[:, sl] @ W
        nU = float(np.linalg.norm(U))
        nV = float(np.linalg.norm(Vn[:, sl]))
        g = _gamma(*Vn.shape, U.shape[1], spec.P.shape[0])
        amp = 1.0 + nU * nU
        be = spec.basis_err  # the computed P, Qt are within be of exactly orthonormal ones: coordinates move
        nR = float(np.linalg.norm(R_M[:, sl]))
        dR = self._residual_error(Vn, U, R_M, sl) + be * nR
        dG = 2.0 * spec.err * nR
        dS = g * (float(np.linalg.norm(np.abs(dual.Gamma) @ np.abs(U).T[:, sl])) + float(np.linalg.norm(S))) + (
            be * float(np.linalg.norm(S)))
        d_pen = g * (pen + float(np.sum(np.abs(S * Vn[:, sl])))) + (2 * be + be * be) * float(
            np.linalg.norm(S)) * nV
        radius = (rho / self.l1n if self.l1n > 0 else float("inf")) + nV
        return split_bound(spec, m, Rt, St, Vt, pen, lambda j: self._kappa(dual, j, rho, cols), dR, dG, dS, d_pen,
                           radius, q_val, spec.err, amp)

    def certify(
        self, V: np.ndarray, U: np.ndarray, rtol: float = DEFAULT_RTOL, step: str = "v_step", atol: float = 0.0
    ) -> CertificateReport:
        sizes = self.sizes
        Vn = self._to_n(V)
        a2 = self.alpha * self.alpha
        with np.errstate(over="ignore", invalid="ignore"):
            terms = objective_terms(Vn, U, self.nd, sizes, self.l1n, self.l2n)
            Fn = terms.total
        F = Fn * a2 if np.isfinite(Fn) else float("inf")
        if not np.isfinite(F):
            return _finish(step, F, np.inf, np.inf, rtol, atol, 0.0, not self.spec.full_rank, "", None)
        pen = self.l1n * terms.r_norm + self.l2n * terms.a_norm
        q_val = Fn - pen - self.nd.cz - self.nd.cy  # q minus its constant: ‖AV − Bz‖² + ‖AVU − By‖²
        N = self._neg_gradient_n(Vn, U)
        R_M = self._residual_n(Vn, U)
        mu_uu, W = np.linalg.eigh(U @ U.T)
        m = 1.0 + np.maximum(mu_uu, 0.0)
        # Radius of the penalty on the sublevel set: h(V') ≤ F_U(V) − min q = pen + (q(V) − min q),
        # and q(V) − min q = ‖P_range(A) R_M M^{-1/2}‖² ≤ ‖R_M M^{-1/2}‖² (whatever the conditioning
        # of A), or the losses themselves, whichever is smaller.
        dec = (float(np.sqrt(np.sum((R_M @ W) ** 2 / m[None, :]))) + self._residual_error(Vn, U, R_M)) ** 2
        rho = (pen + min(q_val, dec)) * (1 + _gamma(*Vn.shape, U.shape[1]))
        per_column = step == "representation"
        if self.data.form == "raw" and not per_column:
            rho = self._rho_in_range(Vn, U, R_M, W, m, pen, rho)
        scale = max(float(RNorm(sizes).block_norms(Vn).max(initial=0.0)),
                    float(ANorm(sizes).block_norms(Vn, U).max(initial=0.0)), self.v_scale * self.beta / self.alpha)
        cands = [(f"{variant}@{t:g}", dict(variant=variant, threshold=t * scale))
                 for variant in ("clip", "direction") for t in THRESHOLDS]
        cands.append(("subgradient", dict(exact_subgradient=True)))
        best, best_name, best_cols, sub_dual = None, "", None, None
        for name, kw in cands:
            dual = v_step_dual(N, Vn, U, sizes, self.l1n, self.l2n, **kw)
            if name == "subgradient":
                sub_dual = dual
            if per_column:
                # Eq. (3): c independent group lassos; each column has its own sublevel set.
                col_terms = []
                for i in range(Vn.shape[1]):
                    cs = slice(i, i + 1)
                    pen_i = self.l1n * float(RNorm(sizes).block_norms(Vn[:, cs]).sum())
                    res_i = self.nd.A @ Vn[:, cs] - self.nd.Bz[:, cs]
                    q_i = float(np.sum(res_i**2))
                    rho_i = (q_i + pen_i) * (1 + _gamma(*Vn.shape))
                    col_terms.append(self._bound(dual, Vn, U, np.eye(1), np.ones(1), R_M, pen_i, rho_i, q_i, cs))
                total = sum(t.total for t in col_terms)
                sb = col_terms[int(np.argmax([t.total for t in col_terms]))]
                sb = SplitBound(total, sum(t.penalty_gap for t in col_terms), sum(t.curved for t in col_terms),
                                sum(t.flat for t in col_terms), sum(t.kappa for t in col_terms),
                                sum(t.perturbation for t in col_terms), sb.curved_directions,
                                next((t.reason for t in col_terms if t.reason), ""))
                cols = [t.total * a2 for t in col_terms]
            else:
                sb, cols = self._bound(dual, Vn, U, W, m, R_M, pen, rho, q_val), None
            if best is None or sb.total < best.total:
                best, best_name, best_cols = sb, name, cols
        # Strong convexity, on the exact subgradient (∞ unless every direction is certified curved).
        mu_n = 2.0 * self.spec.lambda_min * float(m.min())
        g = sub_dual.S - N
        dG = (2.0 * (self.spec.smax * self._residual_error(Vn, U, R_M) + self.spec.err * float(np.linalg.norm(R_M)))
              + _gamma(*Vn.shape) * float(np.linalg.norm(g)))
        sub = (float(np.linalg.norm(g)) + dG) ** 2 / (2.0 * mu_n) if mu_n > 0 else float("inf")
        with np.errstate(over="ignore"):  # back to the caller's units; a modulus beyond 1e308 is reported as inf
            mu = mu_n * self.beta**2
        return _finish(step, F, best.total * a2, sub * a2, rtol, atol, mu, not self.spec.full_rank,
                       best_name, _rescale_terms(best, a2), best.reason, best_cols)


def _rescale_terms(sb: SplitBound, f: float) -> SplitBound:
    return SplitBound(sb.total * f, sb.penalty_gap * f, sb.curved * f, sb.flat * f, sb.kappa * f,
                      sb.perturbation * f, sb.curved_directions, sb.reason)


class UStepCertifier:
    """Certificates for min_U F(V, U) with V fixed (the design is AV)."""

    def __init__(self, data: LeastSquaresData, modality_sizes: Sequence[int], lam2: float, V: np.ndarray):
        self.data = data
        self.sizes = tuple(int(s) for s in modality_sizes)
        self.lam2 = float(lam2)
        self.V = V
        self.alpha, self.beta = _data_scales(data)
        self.nd = _scaled(data, self.alpha, self.beta)
        self.Vn = V * (self.beta / self.alpha)
        with np.errstate(over="ignore", invalid="ignore"):
            self.AV = self.nd.A @ self.Vn
        self.finite = bool(np.all(np.isfinite(self.AV)))
        # |A||V|: the component-wise rounding bound of AV, which is also the design's own error.
        self._absAV = np.abs(self.nd.A) @ np.abs(self.Vn)
        self.l2n = self.lam2 / (self.alpha * self.beta)
        if self.finite:
            sA = float(np.linalg.norm(self.nd.A, 2))
            nV = float(np.linalg.norm(self.Vn))
            # AV carries the rounding of the product and the data perturbation of A (QR and SVD-level).
            e_A = (SAFETY * max(self.nd.A.shape) * EPS * sA + _qr_error(data, sA)) * nV
            self.spec = Spectral.of(self.AV, extra_err=_gamma(self.nd.d) * float(np.linalg.norm(self._absAV, 2)) + e_A)
        else:
            self.spec = Spectral(np.zeros((1, 0)), np.zeros(0), np.zeros((0, V.shape[1])), V.shape[1], 0.0)
        self.sigma_plus = _smallest_nonzero_singular_value(self.Vn) if self.finite else 0.0

    def objective(self, U: np.ndarray) -> float:
        """‖XVU − Y‖² + λ2 ‖VU‖_A: the U-dependent part of Eq. (4), in the caller's units."""
        with np.errstate(over="ignore", invalid="ignore"):
            f = (float(np.sum((self.AV @ U - self.nd.By) ** 2)) + self.nd.cy
                 + self.l2n * ANorm(self.sizes).value(self.Vn, U))
        return f * self.alpha**2 if np.isfinite(f) else float("inf")

    def _kappa(self, dual, j: int, rho: float, U: np.ndarray, radius: float, dS: float) -> tuple[float, str]:
        """κ ≥ −⟨S_T, U'⟩ over the searched part of the sublevel set (see :meth:`_radius`)."""
        spec = self.spec
        S_T = dual.S - spec.range_part(dual.S, j)
        if not np.any(S_T):
            return 0.0, ""
        opts = []
        nS_T = float(np.linalg.norm(S_T))
        reach = float(np.linalg.norm(U)) * (1 + 4 * EPS) + radius  # ≥ ‖U'‖ on that part
        if np.isfinite(radius):
            # −⟨S_T, U'⟩ ≤ ‖S_T‖ ‖U'‖, with the rounding of S_T (and of S itself, dS) added.
            opts.append((nS_T + _gamma(*self.Vn.shape, U.shape[1]) * float(np.linalg.norm(dual.S)) + dS) * reach)
        # Write S_T = VᵀΓ_T (least squares): then −⟨S_T, U'⟩ = −⟨Γ_T, VU'⟩ ≤ max_j ‖Γ_T[g_j]‖ · A(V, U'),
        # plus ‖S_T − VᵀΓ_T‖ ‖U'‖ for what the fit misses (rounding size, or charged through the radius).
        G_T = np.linalg.lstsq(self.Vn.T, S_T, rcond=None)[0]
        miss = float(np.linalg.norm(self.Vn.T @ G_T - S_T))
        scale = float(np.linalg.norm(self.Vn)) * float(np.linalg.norm(G_T)) + nS_T
        if miss <= _gamma(*self.Vn.shape) * scale or np.isfinite(radius):
            b = max(float(np.linalg.norm(G_T[g])) for g in modality_slices(self.sizes)) * (1 + 4 * EPS)
            opts.append(rho * _ratio(b, self.l2n) + (miss * reach if np.isfinite(radius) else 0.0))
        kappa = min(opts, default=float("inf"))
        if np.isfinite(kappa):
            return kappa, ""
        l = j + int(np.argmax(np.linalg.norm(spec.Qt[j:] @ S_T, axis=1))) if j < spec.s.size else 0
        sv = float(spec.s[l]) if spec.s.size else 0.0
        return float("inf"), (f"direction {l} of the U-step design XV (singular value {sv * self.alpha:.3g}, "
                              f"{sv / max(spec.smax, 1e-300):.1e} relative) has no certified curvature and the dual "
                              f"candidate's weight on it is not paid for by the A-norm (lam2 = {self.lam2:g})")

    def _radius(self, U: np.ndarray, rho: float) -> float:
        """R ≥ ‖U' − U‖ over the part of the sublevel set that must be searched (docs/mathematics.md §7).

        F_V(U') depends on U' only through VU', so F_V(U + Δ) = F_V(U + ΠΔ) with Π the
        orthogonal projector onto range(Vᵀ): the infimum is the same over Δ ∈ range(Vᵀ)
        (columns), where ‖VΔ‖_F ≥ σ₊(V) ‖Δ‖_F. On the sublevel set λ2 ‖VU'‖_F ≤ λ2 A(V, U') ≤ ρ,
        so ‖Δ‖_F ≤ (ρ/λ2 + ‖VU‖_F) / σ₊(V). Infinite when λ2 = 0 or when σ₊(V) is not certified.
        """
        if not np.any(self.Vn):
            return 0.0  # V = 0: F_V is constant, Δ ∈ range(Vᵀ) = {0}
        if self.l2n <= 0 or self.sigma_plus <= 0:
            return float("inf")
        VU = self.Vn @ U
        g = _gamma(*self.Vn.shape, U.shape[1])
        nVU = float(np.linalg.norm(VU)) + g * float(np.linalg.norm(np.abs(self.Vn) @ np.abs(U)))
        return (rho / self.l2n + nVU) * (1 + g) / self.sigma_plus

    def _bound(self, dual, U, R, pen, rho, q_val) -> SplitBound:
        spec = self.spec
        Rt = spec.P.T @ R
        St = spec.Qt @ dual.S
        Ut = spec.Qt @ U
        g = _gamma(*self.Vn.shape, U.shape[1], spec.P.shape[0])
        dR = g * (float(np.linalg.norm(self._absAV @ np.abs(U) + np.abs(self.nd.By))) + float(np.linalg.norm(R)))
        dG = 2.0 * spec.err * float(np.linalg.norm(R))
        dS = g * (float(np.linalg.norm(np.abs(self.Vn.T) @ np.abs(dual.Gamma))) + float(np.linalg.norm(St)))
        d_pen = g * (pen + float(np.sum(np.abs(dual.S * U))))
        radius = self._radius(U, rho)
        return split_bound(spec, np.ones(U.shape[1]), Rt, St, Ut, pen,
                           lambda j: self._kappa(dual, j, rho, U, radius, dS), dR, dG, dS, d_pen, radius, q_val,
                           spec.err, 1.0)

    def certify(self, U: np.ndarray, rtol: float = DEFAULT_RTOL, atol: float = 0.0) -> CertificateReport:
        sizes, a2 = self.sizes, self.alpha**2
        F = self.objective(U)
        if not (np.isfinite(F) and self.finite):
            return _finish("u_step", float("inf"), np.inf, np.inf, rtol, atol, 0.0, True, "", None)
        Fn = F / a2
        pen = self.l2n * ANorm(sizes).value(self.Vn, U)
        R = self.AV @ U - self.nd.By
        q_val = float(np.sum(R**2))
        rho = (Fn - self.nd.cy) * (1 + _gamma(*self.Vn.shape, U.shape[1]))
        N = -2.0 * (self.AV.T @ R)
        smax = self.spec.smax
        w_scale = (float(np.linalg.norm(self.AV.T @ self.nd.By)) / smax / smax * float(np.linalg.norm(self.Vn))
                   if smax > 0 else 0.0)
        scale = max(float(ANorm(sizes).block_norms(self.Vn, U).max(initial=0.0)), w_scale, 1e-300)
        best, best_name = None, ""
        for t in THRESHOLDS:
            sb = self._bound(u_step_dual(N, self.Vn, U, sizes, self.l2n, threshold=t * scale), U, R, pen, rho, q_val)
            if best is None or sb.total < best.total:
                best, best_name = sb, f"fit@{t:g}"
        sub_dual = u_step_dual(N, self.Vn, U, sizes, self.l2n, exact_subgradient=True)
        sb = self._bound(sub_dual, U, R, pen, rho, q_val)
        if sb.total < best.total:
            best, best_name = sb, "subgradient"
        mu = 2.0 * self.spec.lambda_min
        g = sub_dual.S - N
        dG = 2.0 * smax * _gamma(*self.Vn.shape, U.shape[1]) * (smax * float(np.linalg.norm(U))
                                                                  + float(np.linalg.norm(self.nd.By)))
        sub = (float(np.linalg.norm(g)) + dG) ** 2 / (2.0 * mu) if mu > 0 else float("inf")
        return _finish("u_step", F, best.total * a2, sub * a2, rtol, atol, mu * self.alpha**2,
                       not self.spec.full_rank, best_name, _rescale_terms(best, a2), best.reason)


def _data(X: object, Y: object | None, Z: object | None, measured: bool) -> LeastSquaresData:
    """Compressed data (the modelled backward error), or X itself when it is to be measured on X."""
    if measured:
        return LeastSquaresData.raw(*check_arrays(X, Y, Z, z_labels=True), validated=True)
    return least_squares_data(X, Y, Z)


def certify_v_step(
    V: object, U: object, X: object, Y: object, Z: object, modality_sizes: Sequence[int],
    lam1: float, lam2: float, *, rtol: float = DEFAULT_RTOL, atol: float = 0.0, measured: bool = False,
) -> CertificateReport:
    """Certify V for the V-step min_V F(V, U) of Eq. (4) (U fixed).

    Parameters
    ----------
    V : (d, c); U : (c, r); X : (n, d); Y : (n, r) or (n,); Z : (n, c) one-hot or (n,) labels.
    modality_sizes, lam1, lam2 : as in Eq. (4).
    rtol, atol : ``ok`` iff ``bound <= rtol · |F(V, U)| + atol`` (``atol`` is an explicit absolute floor).
    measured : certify on X itself with the SVD's backward error measured (docs/mathematics.md §7,
        "Measured backward error"): tighter on rank-deficient X, about 10 products of the size of X
        more work; default the thin-QR compression with the modelled backward error.

    Returns
    -------
    CertificateReport
        ``objective`` is F(V, U) of Eq. (4) itself; ``bound`` ≥ F(V, U) − min_V' F(V', U).
    """
    data = _data(X, Y, Z, measured)
    sizes, l1, l2 = sizes_and_lambdas(modality_sizes, data.d, lam1, lam2)
    Vm = as_block(V, "V", (data.d, data.c))
    Um = as_block(U, "U", (data.c, data.r))
    return VStepCertifier(data, sizes, l1, l2, measured=measured).certify(Vm, Um, rtol, atol=atol)


def certify_u_step(
    V: object, U: object, X: object, Y: object, modality_sizes: Sequence[int], lam2: float,
    *, rtol: float = DEFAULT_RTOL, atol: float = 0.0,
) -> CertificateReport:
    """Certify U for the U-step min_U ‖XVU − Y‖² + λ2 ‖VU‖_A (V fixed).

    ``objective`` is that U-step objective; F(V, U) differs from it by the constant
    ‖XV − Z‖² + λ1 ‖V‖_R, so ``bound`` also bounds F(V, U) − min_U' F(V, U').
    """
    Vm = as_float_matrix(V, "V", allow_1d=True)
    data = least_squares_data(X, Y, None, c=Vm.shape[1])
    sizes, _, l2 = sizes_and_lambdas(modality_sizes, data.d, 0.0, lam2)
    Vm = as_block(Vm, "V", (data.d, Vm.shape[1]))
    Um = as_block(U, "U", (Vm.shape[1], data.r))
    return UStepCertifier(data, sizes, l2, Vm).certify(Um, rtol, atol)


def certify_representation(
    V: object, X: object, Z: object, modality_sizes: Sequence[int], lam1: float, *, rtol: float = DEFAULT_RTOL,
    atol: float = 0.0, measured: bool = False,
) -> CertificateReport:
    """Certify V for Eq. (3), min_V ‖XV − Z‖² + λ1 ‖V‖_R (Eq. 1 when λ1 = 0).

    Eq. (3) is c independent group lassos (one per column, modalities as groups); the
    Fenchel gap separates the same way and ``per_column`` lists each column's bound.
    ``measured`` as in :func:`certify_v_step`.
    """
    data = _data(X, None, Z, measured)  # Y = 0 and U = 0: the V-step objective is Eq. (3)
    sizes, l1, _ = sizes_and_lambdas(modality_sizes, data.d, lam1, 0.0)
    Vm = as_block(V, "V", (data.d, data.c))
    return VStepCertifier(data, sizes, l1, 0.0, measured=measured).certify(Vm, np.zeros((data.c, 1)), rtol,
                                                                           step="representation", atol=atol)
