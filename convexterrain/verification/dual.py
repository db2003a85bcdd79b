"""Dual-feasible candidates S for the two block steps (docs/mathematics.md §7).

V-step (U fixed). The penalty λ1 R(V) + λ2 A(V, U) is a sum of norms of linear images
of V, so for every

    S = Aₛ + [Γ_j Uᵀ]_j   with   ‖Aₛ[g_j, i]‖ ≤ λ1,  ‖Γ_j‖_F ≤ λ2,

λ1 R(V') + λ2 A(V', U) ≥ ⟨S, V'⟩ for all V' (Cauchy–Schwarz block by block). Any such S
yields a lower bound on min F_U; the best S at the optimum is −∇q(V*). The candidates
built here split N = −∇q(V) into a feasible Aₛ + ΓUᵀ:

* Γ_j = λ2 V^jU/‖V^jU‖_F where V^jU is (numerically) non-zero; at a zero block the
  Γ_j in the λ2-ball that fits the block of N best in Frobenius norm
  (:meth:`~convexterrain.tral.penalties.ANorm.fit_zero_block`, exact);
* Aₛ per (modality, class) block: either the remainder N − ΓUᵀ clipped to norm λ1
  (``"clip"``) or the subgradient direction λ1 v/‖v‖ at non-zero blocks and the clipped
  remainder at zero blocks (``"direction"``).

U-step (V fixed). λ2 Σ_j ‖V^jU‖_F ≥ ⟨VᵀΓ, U⟩ for ‖Γ_j‖_F ≤ λ2, so S = VᵀΓ.

What counts as a "zero" block is a heuristic threshold; every candidate is feasible
whatever the threshold, so the certificates try several and keep the smallest bound.
Every per-block formula (directions, clipping to the dual balls, the zero-block fit) is
the penalty objects' own (:mod:`convexterrain.tral.penalties`).

Feasibility in floating point: a block rescaled to norm λ has computed norm λ(1 ± a few u),
so every block is shrunk by the factor ``SHRINK = 1 − 16u``, which makes the stored parts
feasible exactly; S is their product, whose rounding the certificates charge separately.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..tral.groups import modality_slices
from ..tral.penalties import ANorm, RNorm

SHRINK = 1.0 - 16.0 * float(np.finfo(float).eps)


@dataclass(frozen=True)
class VDual:
    """A feasible V-step dual candidate: S = A_part + Gamma Uᵀ."""

    A_part: np.ndarray  # (d, c), block norms ≤ λ1
    Gamma: np.ndarray  # (d, r), row-block Frobenius norms ≤ λ2
    S: np.ndarray  # (d, c)
    variant: str
    threshold: float


def v_step_dual(
    N: np.ndarray,
    V: np.ndarray,
    U: np.ndarray,
    sizes: tuple[int, ...],
    lam1: float,
    lam2: float,
    variant: str = "clip",
    threshold: float = 0.0,
    exact_subgradient: bool = False,
) -> VDual:
    """Split ``N = −∇q(V)`` into a feasible ``A_part + Gamma Uᵀ`` (see module docstring).

    Parameters
    ----------
    N : (d, c) negative gradient of the smooth part at V.
    threshold : blocks with norm ≤ ``threshold`` are treated as zero.
    exact_subgradient : if true, the result is an element of ∂(λ1 R + λ2 A)(V): the
        directions are used at every block with norm > 0 (``threshold`` ignored) and only
        exactly-zero blocks get a free ball element. Needed for the subgradient bound.
    """
    d, c = V.shape
    r = U.shape[1]
    thr = 0.0 if exact_subgradient else float(threshold)
    use_dir = exact_subgradient or variant == "direction"
    rn, an = RNorm(tuple(sizes), lam1), ANorm(tuple(sizes), lam2)
    # λ1 v/‖v‖ at the blocks that carry a direction (those above the threshold).
    fixed = lam1 * rn.subgradient(V, thr) if lam1 > 0 and use_dir else np.zeros((d, c))
    Gamma = np.zeros((d, r))
    if lam2 > 0:
        Gamma = lam2 * an.gammas(V, U, thr)
        for j, g in enumerate(modality_slices(sizes)):
            if not an.generalized_support(V, U, thr)[j]:
                # Zero block of VU: the Γ in the λ2-ball that best fits what the fixed
                # directions leave of N (zero target on columns that carry a direction).
                gam, _ = an.fit_zero_block(N[g] - fixed[g], U)
                Gamma[g] = -lam2 * gam
    A_part = np.zeros((d, c))
    if lam1 > 0:
        # The remainder clipped to the λ1-ball, except where the direction is used.
        clipped = rn.project_dual_ball(N - Gamma @ U.T)
        directed = np.repeat(rn.generalized_support(V, thr), sizes, axis=0) if use_dir else np.zeros((d, c), bool)
        A_part = np.where(directed, fixed, clipped)
    A_part *= SHRINK
    Gamma *= SHRINK
    S = A_part + Gamma @ U.T
    name = "subgradient" if exact_subgradient else variant
    return VDual(A_part, Gamma, S, name, thr)


@dataclass(frozen=True)
class UDual:
    """A feasible U-step dual candidate: S = VᵀGamma."""

    Gamma: np.ndarray  # (d, r), row-block norms ≤ λ2
    S: np.ndarray  # (c, r)
    threshold: float


def u_step_dual(
    N: np.ndarray,
    V: np.ndarray,
    U: np.ndarray,
    sizes: tuple[int, ...],
    lam2: float,
    threshold: float = 0.0,
    exact_subgradient: bool = False,
) -> UDual:
    """Choose Γ with ``VᵀΓ ≈ N = −∇q(U)``: directions at non-zero V^jU, fitted and clipped elsewhere."""
    d, r = V.shape[0], U.shape[1]
    thr = 0.0 if exact_subgradient else float(threshold)
    Gamma = np.zeros((d, r))
    if lam2 <= 0:
        return UDual(Gamma, np.zeros_like(N), thr)
    an = ANorm(tuple(sizes), lam2)
    Gamma = lam2 * an.gammas(V, U, thr)
    slices = modality_slices(sizes)
    zero = np.flatnonzero(~an.generalized_support(V, U, thr))
    if zero.size:
        rows = np.concatenate([np.arange(slices[j].start, slices[j].stop) for j in zero])
        rem = N - V.T @ Gamma
        # Minimum-norm Γ_Z with V_Zᵀ Γ_Z = rem (least squares), then each block clipped.
        Gamma[rows] = np.linalg.lstsq(V[rows].T, rem, rcond=None)[0]
        Gamma[rows] = an.project_dual_ball(Gamma)[rows]
    Gamma *= SHRINK
    return UDual(Gamma, V.T @ Gamma, thr)
