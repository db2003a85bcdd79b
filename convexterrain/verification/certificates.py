"""Optimality certificates for the convex TRAL steps (docs/mathematics.md §7).

A certificate is a *proven* upper bound on the suboptimality of a point for one convex
step: the V-step min_V F(V, U), the U-step min_U F(V, U) and Eq. (3). Two bounds are
computed and the smaller is reported:

Duality gap (Fenchel). For the V-step, q(V) = ‖AV − Bz‖² + ‖AVU − By‖² + cz + cy is the
smooth part (Hessian 2 (M ⊗ G), M = I + UUᵀ, G = AᵀA = XᵀX) and, for any feasible S of
:mod:`.dual`, min F_U ≥ inf_V' [q(V') + ⟨S, V'⟩]. Writing S = S_r + S_n with S_r in the
range of G and S_n orthogonal to it,

    F_U(V) − min F_U  ≤  ⟨E, G⁺ E M⁻¹⟩ + (P(V) − ⟨S_r, V⟩) + κ,     E = (∇q(V) + S_r)/2,

where P = λ1 R + λ2 A (Eqs. 2, 5) and κ = F_U(V) · max(a/λ1, b/λ2) pays for S_n: a and b
are the largest block norms of S_n's R- and A-parts, and the minimiser satisfies
λ1 R(V*) + λ2 A(V*) ≤ F_U(V*) ≤ F_U(V) because q ≥ 0. With non-singular G, S_n = 0 and
this is the classical gap c0 − ⟨C, G⁻¹CM⁻¹⟩ of docs/mathematics.md §7 (C = B − S/2), rewritten so
that no large constant cancels: the first term is the exact excess of the quadratic
q + ⟨S_r, ·⟩ over its minimum. The U-step is the same with A → AV and M → I.

Strong convexity. F_U is μ-strongly convex with μ = 2 λ_min(G)(1 + λ_min(UUᵀ)), so for
any subgradient g, F_U(V) − min F_U ≤ ‖g‖²/(2μ); infinite when G is singular. It is
never tighter than the duality gap at the same subgradient (which equals
⟨g/2, G⁻¹ (g/2) M⁻¹⟩ ≤ ‖g‖²/(2μ)), and is reported because it is the textbook bound
and shows how loose it gets on ill-conditioned data.

Both bounds include a rounding allowance of ``1e-12 · max(1, |F|, c0)`` (c0 = ‖Z‖² +
‖Y‖²), far above double-precision error in evaluating F and far below the tolerance.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .._validation import as_float_matrix
from ..tral.groups import modality_slices
from ..tral.norms import ANorm, RNorm
from ..tral.objective import objective_terms
from ..tral.stats import LeastSquaresData
from .dual import u_step_dual, v_step_dual
from .inputs import as_block, least_squares_data, sizes_and_lambdas
from .quadratic import Spectral
from .reports import Report, fmt

DEFAULT_RTOL = 1e-6
ROUNDING = 1e-12
# Relative block-norm levels below which a block is *treated* as zero when building dual
# candidates; each candidate is feasible, so trying several only tightens the bound.
THRESHOLDS = (0.0, 1e-10, 1e-8, 1e-6, 1e-4)


@dataclass
class CertificateReport(Report):
    """Certificate for one convex step.

    Attributes
    ----------
    step : "v_step", "u_step" or "representation" (Eq. 3).
    bound : proven upper bound on F(point) − min F of this step (absolute, Eq. 4 scale).
    bound_duality_gap, bound_subgradient : the two bounds (``inf`` when not available).
    objective : the step's objective at the point (see the function docs for its constant).
    lower_bound : objective − bound, a certified lower bound on the step's minimum.
    rtol, tolerance : ``ok`` means ``bound <= tolerance = rtol · max(1, |objective|)``.
    mu : strong-convexity modulus (0 when the Gram matrix is singular).
    singular : whether the step's Gram matrix (G or VᵀGV) is singular.
    per_column : for Eq. (3), the bound of each column's group lasso (they sum to ``bound``).
    """

    step: str = ""
    bound: float = float("inf")
    bound_duality_gap: float = float("inf")
    bound_subgradient: float = float("inf")
    objective: float = float("nan")
    lower_bound: float = float("-inf")
    rtol: float = DEFAULT_RTOL
    tolerance: float = 0.0
    mu: float = 0.0
    singular: bool = False
    per_column: list = field(default_factory=list)

    @property
    def relative_bound(self) -> float:
        return self.bound / max(1.0, abs(self.objective))


def _ratio(a: float, lam: float) -> float:
    if a <= 0:
        return 0.0
    return a / lam if lam > 0 else float("inf")


def _finish(step: str, F: float, dual: float, sub: float, rtol: float, mu: float, singular: bool,
            best: str, per_column: list | None = None) -> CertificateReport:
    bound = min(dual, sub)
    tol = rtol * max(1.0, abs(F))
    ok = bool(np.isfinite(bound) and bound <= tol)
    summary = (
        f"{step}: F = {fmt(F)}, certified F - min F <= {fmt(bound)} "
        f"(relative {fmt(bound / max(1.0, abs(F)))}; duality gap {fmt(dual)}, strong-convexity "
        f"{fmt(sub)}{', Gram singular' if singular else ''}); tolerance {rtol:g}*max(1,|F|) = {fmt(tol)}"
    )
    figures = {
        "bound": bound, "relative_bound": bound / max(1.0, abs(F)), "bound_duality_gap": dual,
        "bound_subgradient": sub, "objective": F, "lower_bound": F - bound, "rtol": rtol,
        "tolerance": tol, "mu": mu, "singular": singular, "dual_candidate": best,
    }
    if per_column:
        figures["per_column"] = per_column
    return CertificateReport(
        name=f"certificate[{step}]", ok=ok, summary=summary, figures=figures, step=step, bound=bound,
        bound_duality_gap=dual, bound_subgradient=sub, objective=F, lower_bound=F - bound, rtol=rtol,
        tolerance=tol, mu=mu, singular=singular, per_column=list(per_column or []),
    )


class VStepCertifier:
    """Certificates for min_V F(V, U) on fixed data; the SVD of A is computed once.

    Parameters
    ----------
    data : LeastSquaresData (raw or compressed; compressed is much cheaper).
    modality_sizes, lam1, lam2 : as in Eq. (4).
    """

    def __init__(self, data: LeastSquaresData, modality_sizes: Sequence[int], lam1: float, lam2: float):
        self.data = data
        self.sizes = tuple(int(s) for s in modality_sizes)
        self.lam1, self.lam2 = float(lam1), float(lam2)
        self.spec = Spectral.of(data.A)
        self.c0 = data.zz + data.yy
        # A natural size of V, ‖XᵀZ‖/‖XᵀX‖ (≤ the least-squares V's norm): zero-block
        # thresholds are relative to it too, so a V that is tiny everywhere (large λ,
        # first-order solver) is not mistaken for one with all blocks "non-zero".
        smax = float(self.spec.s[0]) if self.spec.rank else 1.0
        self.v_scale = max(float(np.linalg.norm(data.xtz)) / smax**2, 1e-300)

    def neg_gradient(self, V: np.ndarray, U: np.ndarray) -> np.ndarray:
        """−∇q(V) = −2 Aᵀ[(AV − Bz) + (AVU − By)Uᵀ], in residual form (no cancellation of XᵀZ)."""
        AV = self.data.A @ V
        res = (AV - self.data.Bz) + (AV @ U - self.data.By) @ U.T
        return -2.0 * (self.data.A.T @ res)

    def _gap(self, dual, N, V, U, F, pen, Minv, per_column: bool):
        spec, sizes = self.spec, self.sizes
        delta = dual.S - N  # = ∇q + S: the dual residual, computed without cancellation
        kappa = 0.0
        S_r = dual.S
        a_cols = None
        if not spec.full_rank:
            S_n = dual.S - spec.range_part(dual.S)
            S_r = dual.S - S_n
            kappa, a_cols = self._null_cost(S_n, dual, U, max(F - self.q_lower(U), 0.0))
        quad = spec.excess(delta / 2.0, Minv)
        total = quad + (pen - float(np.sum(S_r * V))) + kappa
        cols = None
        if per_column:
            # M = I (Eq. 3): the problem separates over columns and so does every term.
            H = (spec.Qt @ (delta / 2.0)) / spec.s[:, None]
            quad_i = np.sum(H * H, axis=0)
            pen_i = self.lam1 * RNorm(sizes).block_norms(V).sum(axis=0) - np.sum(S_r * V, axis=0)
            cols = (quad_i + pen_i).tolist()
            if kappa > 0:
                # Column i's own ball: λ1 R(v_i*) ≤ F_i(v_i) − min q_i (constants cz dropped on both sides).
                F_i = np.sum((self.data.A @ V - self.data.Bz) ** 2, axis=0) + self.lam1 * RNorm(sizes).block_norms(
                    V
                ).sum(axis=0)
                rho_i = np.maximum(F_i - self.q_lower_columns(), 0.0)
                cols = (np.asarray(cols) + rho_i * np.array([_ratio(x, self.lam1) for x in a_cols])).tolist()
        return total, cols

    def _ls_point(self, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """V_LS = G⁺ B M⁻¹ (an unpenalised minimiser of q) and the A-space residual there."""
        spec, data = self.spec, self.data
        B = data.xtz + data.xty @ U.T
        M = np.eye(U.shape[0]) + U @ U.T
        V_ls = spec.Qt.T @ ((spec.Qt @ B) / spec.s[:, None] ** 2) @ np.linalg.inv(M)
        AV = data.A @ V_ls
        return V_ls, (AV - data.Bz) + (AV @ U - data.By) @ U.T

    def q_lower(self, U: np.ndarray) -> float:
        """A certified lower bound on min_V q(V): q(V_LS) minus its own exact excess."""
        V_ls, res = self._ls_point(U)
        AV = self.data.A @ V_ls
        q = float(np.sum((AV - self.data.Bz) ** 2) + np.sum((AV @ U - self.data.By) ** 2)) + self.data.cz + self.data.cy
        M = np.eye(U.shape[0]) + U @ U.T
        exc = self.spec.excess(self.data.A.T @ res, np.linalg.inv(M))
        return q - exc - ROUNDING * max(1.0, self.c0)

    def q_lower_columns(self) -> np.ndarray:
        """Per-column lower bounds on min ‖A v − Bz_i‖² (U = 0, Eq. 3; constants excluded)."""
        U0 = np.zeros((self.data.c, 1))
        V_ls, res = self._ls_point(U0)
        q = np.sum((self.data.A @ V_ls - self.data.Bz) ** 2, axis=0)
        H = (self.spec.Qt @ (self.data.A.T @ res)) / self.spec.s[:, None]
        return q - np.sum(H * H, axis=0) - ROUNDING * max(1.0, self.c0)

    def _null_cost(self, S_n: np.ndarray, dual, U: np.ndarray, F: float) -> tuple[float, np.ndarray]:
        """κ ≥ −⟨S_n, V*⟩, writing S_n = A_n + Γ_n Uᵀ in the cheapest of three ways.

        ``F`` here is the radius F_U(V) − min q, which bounds λ1 R(V*) + λ2 A(V*, U)
        because F_U(V) ≥ F_U(V*) ≥ min q + λ1 R(V*) + λ2 A(V*, U).

        (i) all of S_n as an R-part, (ii) all as an A-part (Γ_n = S_n (Uᵀ)⁺ when exact),
        (iii) the null parts of the candidate's own R- and A-parts. Each is valid; the
        smallest is used. Also returns the per-column R-part norms of (i) for Eq. (3).
        """
        sizes, spec = self.sizes, self.spec
        rn = RNorm(sizes)
        a_cols = rn.block_norms(S_n).max(axis=0, initial=0.0)
        options = [F * _ratio(float(a_cols.max(initial=0.0)), self.lam1)]
        if self.lam2 > 0 and U.size:
            G_n = S_n @ np.linalg.pinv(U.T)
            if np.linalg.norm(G_n @ U.T - S_n) <= 1e-12 * max(1.0, float(np.linalg.norm(S_n))):
                b = max(float(np.linalg.norm(G_n[g])) for g in modality_slices(sizes))
                options.append(F * _ratio(b, self.lam2))
        A_n = dual.A_part - spec.range_part(dual.A_part)
        G_n = dual.Gamma - spec.range_part(dual.Gamma)
        a = float(rn.block_norms(A_n).max(initial=0.0))
        b = float(max((np.linalg.norm(G_n[g]) for g in modality_slices(sizes)), default=0.0))
        options.append(F * max(_ratio(a, self.lam1), _ratio(b, self.lam2)))
        return min(options), a_cols

    def certify(
        self, V: np.ndarray, U: np.ndarray, rtol: float = DEFAULT_RTOL, step: str = "v_step"
    ) -> CertificateReport:
        sizes, lam1, lam2 = self.sizes, self.lam1, self.lam2
        terms = objective_terms(V, U, self.data, sizes, lam1, lam2)
        F = terms.total
        pen = lam1 * terms.r_norm + lam2 * terms.a_norm
        allowance = ROUNDING * max(1.0, abs(F), self.c0)
        N = self.neg_gradient(V, U)
        c = V.shape[1]
        M = np.eye(c) + U @ U.T
        Minv = np.linalg.inv(M)
        per_column = step == "representation"
        scale = max(float(RNorm(sizes).block_norms(V).max(initial=0.0)),
                    float(ANorm(sizes).block_norms(V, U).max(initial=0.0)), self.v_scale)
        best, best_name, best_cols = float("inf"), "", None
        for variant in ("clip", "direction"):
            for t in THRESHOLDS:
                dual = v_step_dual(N, V, U, sizes, lam1, lam2, variant=variant, threshold=t * scale)
                val, cols = self._gap(dual, N, V, U, F, pen, Minv, per_column)
                if val < best:
                    best, best_name, best_cols = val, f"{variant}@{t:g}", cols
        sub_dual = v_step_dual(N, V, U, sizes, lam1, lam2, exact_subgradient=True)
        val, cols = self._gap(sub_dual, N, V, U, F, pen, Minv, per_column)
        if val < best:
            best, best_name, best_cols = val, "subgradient", cols
        lam_min_uu = float(np.linalg.eigvalsh(U @ U.T).min()) if U.size else 0.0
        mu = 2.0 * self.spec.lambda_min * (1.0 + max(lam_min_uu, 0.0))
        g = sub_dual.S - N
        sub = float(np.sum(g * g)) / (2.0 * mu) if mu > 0 else float("inf")
        if best_cols is not None:
            best_cols = [x + allowance / len(best_cols) for x in best_cols]
        return _finish(step, F, best + allowance, sub + allowance, rtol, mu, not self.spec.full_rank,
                       best_name, best_cols)


class UStepCertifier:
    """Certificates for min_U F(V, U) with V fixed (the design is AV)."""

    def __init__(self, data: LeastSquaresData, modality_sizes: Sequence[int], lam2: float, V: np.ndarray):
        self.data = data
        self.sizes = tuple(int(s) for s in modality_sizes)
        self.lam2 = float(lam2)
        self.V = V
        self.AV = data.A @ V
        self.spec = Spectral.of(self.AV)

    def objective(self, U: np.ndarray) -> float:
        """‖XVU − Y‖² + λ2 ‖VU‖_A: the U-dependent part of Eq. (4)."""
        return float(np.sum((self.AV @ U - self.data.By) ** 2) + self.data.cy
                     + self.lam2 * ANorm(self.sizes).value(self.V, U))

    def q_lower(self) -> float:
        """Certified lower bound on min_U ‖AVU − By‖² + cy (least squares minus its exact excess)."""
        spec = self.spec
        U_ls = spec.Qt.T @ ((spec.Qt @ (self.AV.T @ self.data.By)) / spec.s[:, None] ** 2)
        res = self.AV @ U_ls - self.data.By
        exc = spec.excess(self.AV.T @ res)
        return float(np.sum(res**2)) + self.data.cy - exc - ROUNDING * max(1.0, self.data.yy)

    def _gap(self, dual, N, U, F, pen) -> float:
        delta = dual.S - N
        S_r = dual.S
        kappa = 0.0
        if not self.spec.full_rank:
            S_n = dual.S - self.spec.range_part(dual.S)
            if np.any(S_n):
                # S_n lies in range(Vᵀ); write it as VᵀΓ'' to bound ⟨S_n, U*⟩ by the A-norm ball.
                G2 = np.linalg.lstsq(self.V.T, S_n, rcond=None)[0]
                miss = float(np.linalg.norm(self.V.T @ G2 - S_n))
                if miss > 1e-10 * max(1.0, float(np.linalg.norm(S_n))):
                    kappa = float("inf")
                else:
                    b = max(float(np.linalg.norm(G2[g])) for g in modality_slices(self.sizes))
                    kappa = max(F - self.q_lower(), 0.0) * _ratio(b, self.lam2)
                S_r = dual.S - S_n
        quad = self.spec.excess(delta / 2.0)
        return quad + (pen - float(np.sum(S_r * U))) + kappa

    def certify(self, U: np.ndarray, rtol: float = DEFAULT_RTOL) -> CertificateReport:
        V, sizes, lam2 = self.V, self.sizes, self.lam2
        F = self.objective(U)
        pen = lam2 * ANorm(sizes).value(V, U)
        allowance = ROUNDING * max(1.0, abs(F), self.data.yy)
        N = -2.0 * (self.AV.T @ (self.AV @ U - self.data.By))
        smax = float(self.spec.s[0]) if self.spec.rank else 1.0
        w_scale = float(np.linalg.norm(self.AV.T @ self.data.By)) / smax**2 * float(np.linalg.norm(V))
        scale = max(float(ANorm(sizes).block_norms(V, U).max(initial=0.0)), w_scale, 1e-300)
        best, best_name = float("inf"), ""
        for t in THRESHOLDS:
            val = self._gap(u_step_dual(N, V, U, sizes, lam2, threshold=t * scale), N, U, F, pen)
            if val < best:
                best, best_name = val, f"fit@{t:g}"
        sub_dual = u_step_dual(N, V, U, sizes, lam2, exact_subgradient=True)
        val = self._gap(sub_dual, N, U, F, pen)
        if val < best:
            best, best_name = val, "subgradient"
        mu = 2.0 * self.spec.lambda_min
        g = sub_dual.S - N
        sub = float(np.sum(g * g)) / (2.0 * mu) if mu > 0 else float("inf")
        return _finish("u_step", F, best + allowance, sub + allowance, rtol, mu, not self.spec.full_rank, best_name)


def certify_v_step(
    V: object, U: object, X: object, Y: object, Z: object, modality_sizes: Sequence[int],
    lam1: float, lam2: float, *, rtol: float = DEFAULT_RTOL,
) -> CertificateReport:
    """Certify V for the V-step min_V F(V, U) of Eq. (4) (U fixed).

    Parameters
    ----------
    V : (d, c); U : (c, r); X : (n, d); Y : (n, r) or (n,); Z : (n, c) one-hot or (n,) labels.
    modality_sizes, lam1, lam2 : as in Eq. (4).
    rtol : ``ok`` iff ``bound <= rtol · max(1, |F(V, U)|)``.

    Returns
    -------
    CertificateReport
        ``objective`` is F(V, U) of Eq. (4) itself; ``bound`` ≥ F(V, U) − min_V' F(V', U).
    """
    data = least_squares_data(X, Y, Z)
    sizes, l1, l2 = sizes_and_lambdas(modality_sizes, data.d, lam1, lam2)
    Vm = as_block(V, "V", (data.d, data.c))
    Um = as_block(U, "U", (data.c, data.r))
    return VStepCertifier(data, sizes, l1, l2).certify(Vm, Um, rtol)


def certify_u_step(
    V: object, U: object, X: object, Y: object, modality_sizes: Sequence[int], lam2: float,
    *, rtol: float = DEFAULT_RTOL,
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
    return UStepCertifier(data, sizes, l2, Vm).certify(Um, rtol)


def certify_representation(
    V: object, X: object, Z: object, modality_sizes: Sequence[int], lam1: float, *, rtol: float = DEFAULT_RTOL,
) -> CertificateReport:
    """Certify V for Eq. (3), min_V ‖XV − Z‖² + λ1 ‖V‖_R (Eq. 1 when λ1 = 0).

    Eq. (3) is c independent group lassos (one per column, modalities as groups); the
    Fenchel gap separates the same way and ``per_column`` lists each column's bound.
    """
    data = least_squares_data(X, None, Z)  # Y = 0 and U = 0: the V-step objective is Eq. (3)
    sizes, l1, _ = sizes_and_lambdas(modality_sizes, data.d, lam1, 0.0)
    Vm = as_block(V, "V", (data.d, data.c))
    return VStepCertifier(data, sizes, l1, 0.0).certify(Vm, np.zeros((data.c, 1)), rtol, step="representation")
