"""Convexity probes for F(V, U) of Eq. (4) (docs/mathematics.md §3).

The paper's proof of Theorem 1 ends "because our objective function is convex, Algorithm 1
converges to the global optimal solution". F is biconvex (convex in V for fixed U and in U
for fixed V) but not jointly convex: the term ‖XVU − Y‖² is quartic in (V, U). A probe
produces evidence on the actual data:

* the smallest eigenvalue of the Hessian of the smooth part
  φ(V, U) = ‖XV − Z‖² + ‖XVU − Y‖² at a point, with its eigenvector (ΔV, ΔU); the
  Hessian-vector product is exact (no finite differences);
* a *segment witness*: points P − tΔ, P, P + tΔ with
  F(P) > ½ (F(P − tΔ) + F(P + tΔ)), evaluated with the full F (penalties included,
  which are convex and can only hide a violation). That inequality alone refutes
  convexity; it needs no derivative and no tolerance beyond rounding.

At the origin the Hessian is [[2G, −2XᵀY ⊗ ·], [·, 0]]-shaped: it is indefinite whenever
XᵀY ≠ 0, which is the scalar counterexample's mechanism (f(v, u) = (v − 1)² + (uv − 1)²
at (0, 0)).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse.linalg as spla

from .._validation import as_float_matrix, as_one_hot
from ..solvers.init import least_squares_init
from ..tral.problem import TRALProblem
from .reports import Report, fmt

DENSE_LIMIT = 600  # Hessians up to this dimension are formed densely; beyond, Lanczos (eigsh)


def hessian_vector(problem: TRALProblem, V: np.ndarray, U: np.ndarray, dV: np.ndarray,
                   dU: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact Hessian-vector product of φ(V, U) = ‖XV − Z‖² + ‖XVU − Y‖² in direction (dV, dU)."""
    G, XtY = problem.data.gram, problem.data.xty
    GV, GdV = G @ V, G @ dV
    hV = 2 * GdV + 2 * GdV @ U @ U.T + 2 * GV @ (dU @ U.T + U @ dU.T) - 2 * XtY @ dU.T
    hU = 2 * (dV.T @ GV @ U + V.T @ GdV @ U + V.T @ GV @ dU) - 2 * dV.T @ XtY
    return hV, hU


def smallest_curvature(problem: TRALProblem, V: np.ndarray, U: np.ndarray,
                       seed: int = 0) -> tuple[float, np.ndarray, np.ndarray]:
    """Smallest eigenvalue of ∇²φ at (V, U) and its unit eigenvector as (ΔV, ΔU).

    Exact (dense ``eigh``) up to :data:`DENSE_LIMIT` unknowns; beyond, the exact Rayleigh
    quotient ΔᵀHΔ of a loosely converged Lanczos vector, an upper bound on λ_min.
    """
    d, c, r = problem.shape
    p = d * c + c * r

    def split(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return x[: d * c].reshape(d, c), x[d * c:].reshape(c, r)

    def matvec(x: np.ndarray) -> np.ndarray:
        hV, hU = hessian_vector(problem, V, U, *split(np.asarray(x, dtype=float).ravel()))
        return np.concatenate([hV.ravel(), hU.ravel()])

    if p <= DENSE_LIMIT:
        H = np.column_stack([matvec(e) for e in np.eye(p)])
        w, Q = np.linalg.eigh(0.5 * (H + H.T))
        lam, vec = float(w[0]), Q[:, 0]
    else:
        op = spla.LinearOperator((p, p), matvec=matvec, dtype=float)
        v0 = np.random.default_rng(seed).standard_normal(p)
        # Loose Lanczos tolerance: the reported value is the exact Rayleigh quotient of the
        # returned vector (an upper bound on λ_min, so a negative value is itself proof of
        # negative curvature), and the segment witness is re-evaluated exactly anyway.
        try:
            _, Q = spla.eigsh(op, k=1, which="SA", v0=v0, tol=1e-3, maxiter=300, ncv=min(p - 1, 40))
            vec = Q[:, 0]
        except spla.ArpackNoConvergence as exc:
            vec = exc.eigenvectors[:, 0] if exc.eigenvectors.size else v0
        vec = vec / np.linalg.norm(vec)
        lam = float(vec @ matvec(vec))
    dV, dU = split(vec / np.linalg.norm(vec))
    return lam, dV, dU


@dataclass
class ConvexityReport(Report):
    """Outcome of a convexity probe.

    Attributes
    ----------
    violated : a segment whose midpoint violates convexity was found (F is then provably
        not convex on the data).
    eigenvalue : the most negative Hessian eigenvalue of the smooth part found, at ``point``.
    point : label of the probe point of the witness.
    witness : dict with V, U (the midpoint P), dV, dU (unit direction), t, F(P − tΔ),
        F(P), F(P + tΔ) and the violation F(P) − average.
    probes : per probe point: label, smallest eigenvalue, best violation.
    """

    violated: bool = False
    eigenvalue: float = float("nan")
    point: str = ""
    witness: dict = field(default_factory=dict)
    probes: list = field(default_factory=list)


def _segment_witness(problem: TRALProblem, V, U, dV, dU) -> dict:
    F0 = problem.objective(V, U)
    scale = max(1.0, float(np.sqrt(np.sum(V**2) + np.sum(U**2))))
    best = {"violation": -np.inf}
    for t in scale * np.geomspace(1e-4, 1e2, 61):
        Fm = problem.objective(V - t * dV, U - t * dU)
        Fp = problem.objective(V + t * dV, U + t * dU)
        viol = F0 - 0.5 * (Fm + Fp)
        if viol > best["violation"]:
            best = {"t": float(t), "F_minus": Fm, "F_mid": F0, "F_plus": Fp, "violation": float(viol)}
    return best


def convexity_probe(
    X: object, Y: object, Z: object, modality_sizes: Sequence[int], lam1: float, lam2: float,
    *, points: Sequence[tuple[str, np.ndarray, np.ndarray]] | None = None,
    extra_points: Sequence[tuple[str, np.ndarray, np.ndarray]] = (), seed: int = 0,
) -> ConvexityReport:
    """Look for evidence that F(V, U) of Eq. (4) is not jointly convex on this data.

    Parameters
    ----------
    X, Y, Z, modality_sizes, lam1, lam2 : the problem (Z one-hot or labels; Y may be 1-D).
    points : (label, V, U) probe points; default the origin and Algorithm 1's start
        (least squares, steps 1–2).
    extra_points : probed after ``points`` (e.g. solver solutions beside the defaults).
    seed : start vector of the Lanczos iteration for large problems.

    Returns
    -------
    ConvexityReport
        ``violated`` with a segment witness (exact F values) and the eigenvalue.
    """
    Xm = as_float_matrix(X, "X")
    problem = TRALProblem.from_arrays(Xm, Y, as_one_hot(Z, Xm.shape[0]), modality_sizes, lam1, lam2)
    return convexity_probe_on(problem, points=points, extra_points=extra_points, seed=seed)


def convexity_probe_on(
    problem: TRALProblem, *, points: Sequence[tuple[str, np.ndarray, np.ndarray]] | None = None,
    extra_points: Sequence[tuple[str, np.ndarray, np.ndarray]] = (), seed: int = 0,
) -> ConvexityReport:
    """:func:`convexity_probe` on a prepared problem (no validation, no new factorisation)."""
    d, c, r = problem.shape
    if points is None:
        V0, U0 = least_squares_init(problem)
        points = [("origin", np.zeros((d, c)), np.zeros((c, r))), ("least-squares start", V0, U0)]
    points = [*points, *extra_points]
    probes, best = [], None
    for label, V, U in points:
        V = np.asarray(V, dtype=float)
        U = np.asarray(U, dtype=float)
        lam, dV, dU = smallest_curvature(problem, V, U, seed)
        wit = _segment_witness(problem, V, U, dV, dU) if lam < 0 else {"violation": float("-inf")}
        tol = 1e-9 * max(1.0, abs(problem.objective(V, U)))
        found = wit["violation"] > tol
        probes.append({"point": label, "eigenvalue": lam, "violation": wit["violation"], "violated": bool(found)})
        if found and (best is None or lam < best[1]):
            best = (label, lam, {**wit, "V": V, "U": U, "dV": dV, "dU": dU})
    lam_min = min(p["eigenvalue"] for p in probes)
    if best is None:
        summary = (f"no convexity violation found at {len(probes)} probe point(s); smallest Hessian eigenvalue "
                   f"{fmt(lam_min)}")
        return ConvexityReport(name="convexity", ok=True, summary=summary,
                               figures={"violated": False, "probes": probes, "eigenvalue": lam_min},
                               violated=False, eigenvalue=lam_min, probes=probes)
    label, lam, wit = best
    summary = (f"F is not convex: at the {label}, the Hessian of the smooth part has eigenvalue {fmt(lam)}; along "
               f"its unit eigenvector with t = {fmt(wit['t'])}, F(P) = {fmt(wit['F_mid'])} exceeds the average "
               f"{fmt(0.5 * (wit['F_minus'] + wit['F_plus']))} of F(P - tD) = {fmt(wit['F_minus'])} and "
               f"F(P + tD) = {fmt(wit['F_plus'])} by {fmt(wit['violation'])}")
    figures = {"violated": True, "eigenvalue": lam, "point": label, "probes": probes,
               "witness": {k: v for k, v in wit.items() if k not in ("V", "U", "dV", "dU")}}
    # The report's verdict is about the *claim* "F is convex": evidence against it is a finding.
    return ConvexityReport(name="convexity", ok=True, summary=summary, figures=figures, violated=True,
                           eigenvalue=lam, point=label, witness=wit, probes=probes)


def scalar_counterexample() -> ConvexityReport:
    """docs/mathematics.md §3: d = c = r = m = 1, X = Z = Y = [1], λ = 0, f(v, u) = (v − 1)² + (uv − 1)².

    f(½, ½) = 0.8125 and f(−½, −½) = 2.8125 average 1.8125, below f(0, 0) = 2 at the
    midpoint. Evaluated with the package's own objective.
    """
    one = np.ones((1, 1))
    problem = TRALProblem.from_arrays(one, one, one, (1,), 0.0, 0.0)
    a, b = 0.5 * one, -0.5 * one
    Fa, Fb, Fm = problem.objective(a, a), problem.objective(b, b), problem.objective(0 * one, 0 * one)
    viol = Fm - 0.5 * (Fa + Fb)
    lam, dV, dU = smallest_curvature(problem, 0 * one, 0 * one)
    summary = (f"f(1/2,1/2) = {Fa:g}, f(-1/2,-1/2) = {Fb:g}, midpoint f(0,0) = {Fm:g} > average {0.5 * (Fa + Fb):g}; "
               f"Hessian eigenvalue at the origin {lam:g}")
    wit = {"t": 0.5, "F_minus": Fb, "F_mid": Fm, "F_plus": Fa, "violation": viol}
    return ConvexityReport(name="convexity[scalar]", ok=True, summary=summary,
                           figures={"violated": viol > 0, "eigenvalue": lam, "witness": wit},
                           violated=bool(viol > 0), eigenvalue=lam, point="origin",
                           witness={**wit, "V": 0 * one, "U": 0 * one, "dV": dV, "dU": dU})
