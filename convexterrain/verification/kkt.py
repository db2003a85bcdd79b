"""KKT residuals of the V-step per modality block (docs/mathematics.md §7), and of the U-step.

At a minimiser of the V-step, 0 ∈ ∇q(V) + λ1 ∂R(V) + λ2 ∂_V A(V, U): block (j, i) of the
subgradient is λ1 v/‖v‖ where v = V[g_j, i] ≠ 0 (any ‖s‖ ≤ λ1 at zero), plus λ2 Γ_j Uᵀ
with Γ_j = V^jU/‖V^jU‖_F (any ‖Γ_j‖_F ≤ 1 at zero). The residual g = ∇q + S uses the
best element at zero blocks (:func:`.dual.v_step_dual`, ``"direction"`` variant).

Two figures per modality j are reported:

* ``residual``: ‖g[g_j, :]‖_F, relative to ‖∇q(0)‖_F = 2‖XᵀZ + XᵀYUᵀ‖_F (the size of
  the gradient at V = 0), the classical KKT residual;
* ``displacement``: ‖Δ[g_j, :]‖_F with Δ = ½ G⁺ g M⁻¹, the Newton step of the smooth
  part, relative to ‖V‖_F. Because G couples modalities, a perturbation of one block
  shows up in the residual of every correlated block, but the Newton step undoes it
  where it was made: the displacement localises the offending modality.

A modality *violates* optimality when its relative displacement exceeds ``rtol``
(its relative residual is reported beside it); default ``KKT_RTOL = 1e-4``. Blocks with norm ≤ ``zero_tol`` times
the largest block norm are treated as zero (numerical solvers do not return exact zeros).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from ..tral.datafit import VStepDatafit
from ..tral.groups import modality_slices
from ..tral.penalties import RNorm, block_hessian
from .certificates import UStepCertifier, VStepCertifier
from .dual import u_step_dual, v_step_dual
from .inputs import as_block, least_squares_data, sizes_and_lambdas
from .reports import Report, fmt

# A solution accurate to ε in F is accurate to about √ε in V (F is quadratic near its
# minimiser), so first-order quantities of a conic solution at gap 1e-8 sit near 1e-4.
KKT_RTOL = 1e-4


@dataclass
class KKTReport(Report):
    """Per-modality KKT residuals of the V-step (and the U-step residual when computed).

    Attributes
    ----------
    modalities : one dict per modality: index, name, residual, relative_residual,
        displacement, relative_displacement, ok.
    violating : names of the modalities that violate optimality.
    worst : name of the modality with the largest relative displacement.
    """

    modalities: list = field(default_factory=list)
    violating: list = field(default_factory=list)
    worst: str = ""
    rtol: float = KKT_RTOL


MAX_DENSE = 3000  # up to d·c = 3000 the Newton step uses the full Hessian with the penalties' curvature


def _active_set_newton(cert: VStepCertifier, V: np.ndarray, U: np.ndarray, g: np.ndarray, thr: float) -> np.ndarray:
    """Newton step Δ = H⁻¹ g on the non-zero blocks, H the Hessian of F_U there.

    H = 2 (M ⊗ G) + λ1 Σ (I − v̂v̂ᵀ)/‖v‖ over non-zero R-blocks + λ2 Σ Lᵀ(I − ŵŵᵀ)L/‖w‖ over
    non-zero A-blocks (L: vec V^j ↦ vec V^jU; the curvatures are
    :func:`~convexterrain.tral.penalties.block_hessian`). Blocks treated as zero stay fixed; there
    the displacement is the Jacobi estimate g/diag(H).
    """
    sizes, lam1, lam2, d = cert.sizes, cert.lam1, cert.lam2, V.shape[0]
    c = V.shape[1]
    M = np.eye(c) + U @ U.T
    H = 2.0 * np.kron(M, cert.data.gram)
    free = np.ones(d * c, dtype=bool)
    for g_sl in modality_slices(sizes):
        rows = np.arange(g_sl.start, g_sl.stop)
        for i in range(c):
            idx = i * d + rows
            v = V[g_sl, i]
            nv = float(np.linalg.norm(v))
            if lam1 > 0 and nv <= thr:
                free[idx] = False
            elif lam1 > 0:
                H[np.ix_(idx, idx)] += lam1 * block_hessian(v)
        if lam2 > 0:
            W = V[g_sl] @ U
            nw = float(np.linalg.norm(W))
            if nw > thr:
                L = np.kron(U.T, np.eye(rows.size))  # vec_col(V^j U) = (Uᵀ ⊗ I) vec_col(V^j)
                P = block_hessian(W.ravel(order="F"))
                idx = (np.arange(c)[:, None] * d + rows[None, :]).ravel()
                H[np.ix_(idx, idx)] += lam2 * L.T @ P @ L
    gv = g.ravel(order="F")
    delta = np.zeros_like(gv)
    if free.any():
        Hf = H[np.ix_(free, free)]
        try:
            delta[free] = scipy.linalg.solve(Hf, gv[free], assume_a="sym")
        except (np.linalg.LinAlgError, scipy.linalg.LinAlgWarning):
            # Singular Gram (d > n): the minimum-norm Newton step.
            delta[free] = np.linalg.lstsq(Hf, gv[free], rcond=None)[0]
    fixed = ~free
    delta[fixed] = gv[fixed] / np.maximum(np.diag(H)[fixed], 1e-300)
    return delta.reshape((d, c), order="F")


def kkt_v_step_from(
    cert: VStepCertifier, V: np.ndarray, U: np.ndarray, names: Sequence[str] | None = None,
    rtol: float = KKT_RTOL, zero_tol: float = 1e-8,
) -> KKTReport:
    """:func:`kkt_v_step` on a prepared :class:`VStepCertifier` (no re-factorisation)."""
    sizes, lam1, lam2 = cert.sizes, cert.lam1, cert.lam2
    names = [f"m{j}" for j in range(len(sizes))] if names is None else [str(x) for x in names]
    N = cert.neg_gradient(V, U)
    scale_v = max(float(np.abs(V).max(initial=0.0)), cert.v_scale)
    block_max = float(RNorm(tuple(sizes)).block_norms(V).max())
    thr = zero_tol * max(block_max, scale_v)
    dual = v_step_dual(N, V, U, sizes, lam1, lam2, variant="direction", threshold=thr)
    g = dual.S - N
    grad0 = float(np.linalg.norm(VStepDatafit.from_data(cert.data, U).gradient(np.zeros_like(V))))
    M_inv = np.linalg.inv(np.eye(U.shape[0]) + U @ U.T)
    if V.size <= MAX_DENSE:
        Delta = _active_set_newton(cert, V, U, g, thr)
    else:
        # Δ = ½ G⁺ g M⁻¹ through the SVD of A (G⁺ = Qᵀ diag(1/s²) Q): smooth part only, on the
        # numerically resolved directions (a diagnostic, not a bound). The SVD is of X/β.
        s, Qt = cert.spec.numerical()
        s = s * cert.beta
        Delta = 0.5 * Qt.T @ ((Qt @ g) / s[:, None] ** 2) @ M_inv
    v_norm = max(float(np.linalg.norm(V)), 1e-300)
    rows = []
    for j, sl in enumerate(modality_slices(sizes)):
        res = float(np.linalg.norm(g[sl]))
        disp = float(np.linalg.norm(Delta[sl]))
        rel_disp = disp / v_norm
        rows.append({
            "index": j, "name": names[j], "residual": res, "relative_residual": res / max(grad0, 1e-300),
            "displacement": disp, "relative_displacement": rel_disp, "ok": bool(rel_disp <= rtol),
            "block_residuals": np.linalg.norm(g[sl], axis=0).tolist(),
        })
    violating = [r["name"] for r in rows if not r["ok"]]
    worst = max(rows, key=lambda r: r["relative_displacement"])["name"]
    ok = not violating
    table = "; ".join(f"{r['name']}: res {fmt(r['relative_residual'])}, disp {fmt(r['relative_displacement'])}"
                      for r in rows)
    summary = (f"V-step KKT per modality (relative residual, relative Newton displacement; tol {rtol:g}): {table}. "
               + ("all modalities satisfy the conditions" if ok else f"violating: {', '.join(violating)}"))
    return KKTReport(name="kkt[v_step]", ok=ok, summary=summary,
                     figures={"modalities": rows, "violating": violating, "worst": worst, "rtol": rtol,
                              "zero_tol": zero_tol, "gradient_scale": grad0},
                     modalities=rows, violating=violating, worst=worst, rtol=rtol)


def kkt_v_step(
    V: object, U: object, X: object, Y: object, Z: object, modality_sizes: Sequence[int], lam1: float, lam2: float,
    *, names: Sequence[str] | None = None, rtol: float = KKT_RTOL, zero_tol: float = 1e-8,
) -> KKTReport:
    """KKT residuals of V for the V-step, per modality (see the module docstring).

    Parameters
    ----------
    V (d, c), U (c, r), X (n, d), Y (n, r), Z (n, c) or (n,) labels, modality_sizes, lam1, lam2.
    names : modality names for the report (default ``m0, m1, ...``).
    rtol : a modality violates when its relative displacement exceeds this.
    zero_tol : relative block norm below which a block is treated as zero.
    """
    data = least_squares_data(X, Y, Z)
    sizes, l1, l2 = sizes_and_lambdas(modality_sizes, data.d, lam1, lam2)
    Vm = as_block(V, "V", (data.d, data.c))
    Um = as_block(U, "U", (data.c, data.r))
    return kkt_v_step_from(VStepCertifier(data, sizes, l1, l2), Vm, Um, names, rtol, zero_tol)


def kkt_u_step_from(cert: UStepCertifier, U: np.ndarray, rtol: float = KKT_RTOL, zero_tol: float = 1e-8) -> Report:
    """KKT residual of the U-step: ‖∇q(U) + VᵀΓ‖_F relative to ‖2VᵀXᵀY‖_F."""
    V, sizes, lam2 = cert.V, cert.sizes, cert.lam2
    N = -2.0 * (cert.AV.T @ (cert.AV @ U - cert.data.By))
    dual = u_step_dual(N, V, U, sizes, lam2, threshold=zero_tol * max(float(np.linalg.norm(V @ U)), 1e-300))
    g = dual.S - N
    scale = 2.0 * float(np.linalg.norm(cert.AV.T @ cert.data.By))
    rel = float(np.linalg.norm(g)) / max(scale, 1e-300)
    ok = rel <= rtol
    return Report(name="kkt[u_step]", ok=ok,
                  summary=f"U-step KKT residual {fmt(float(np.linalg.norm(g)))} (relative {fmt(rel)}, tol {rtol:g})",
                  figures={"residual": float(np.linalg.norm(g)), "relative_residual": rel, "rtol": rtol})
