"""The certificates against an exact referee: the four failure modes of issue 7, reproduced.

Each case builds a point, asks a certificate for its bound on F(point) − min F, and
computes the true gap to an explicit witness (the exact minimiser of a λ = 0 step, solved
in rational arithmetic, or a rescaled better point), with both objectives evaluated exactly
(:mod:`convexterrain.verification.exact`). A sound certificate has ``bound ≥ gap`` in
every row; ``ok`` must never be true at a point whose gap exceeds the tolerance.

    python verification/check_certificate_soundness.py [--out verification/results/soundness.json]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from convexterrain.errors import DataError
from convexterrain.provenance import versions
from convexterrain.tral.norms import ball_constrained_lstsq
from convexterrain.verification import certify_representation, certify_u_step, certify_v_step
from convexterrain.verification.exact import (
    _frac,
    exact_lstsq,
    exact_objective,
    exact_objective_frac,
    exact_u_step_lstsq,
    exact_v_step_lstsq,
)
from convexterrain.verification.reports import write_json_atomic


def _row(case, rep, gap, note=""):
    bound = getattr(rep, "bound", float("nan"))
    ok = getattr(rep, "ok", None)
    sound = bool(np.isnan(gap) or bound >= gap)
    return {"case": case, "bound": float(bound), "ok": ok, "exact_gap": float(gap), "sound": sound,
            # The tolerance at the witness's own objective: what ok should have meant.
            "wrongly_ok": bool(ok and not np.isnan(gap) and gap > rep.rtol * abs(rep.objective - gap)), "note": note,
            "reason": getattr(rep, "reason", "")}


def _safe(fn):
    try:
        return fn(), ""
    except (OverflowError, FloatingPointError, ValueError, ZeroDivisionError) as exc:
        return None, f"{type(exc).__name__}: {exc}"[:160]


def case_small_directions(rows):
    """Issue 7, failure 1: singular values of rounding size treated as an exact null space."""
    rng = np.random.default_rng(0)
    n, d, c, r = 20, 6, 3, 2
    sizes = (3, 3)
    X = rng.standard_normal((n, d))
    Y = rng.standard_normal((n, r))
    for scale in (1e-8, 1e-12, 1e-14, 1e-15, 1e-16):
        V = rng.standard_normal((d, c))
        V[:, 2] *= scale
        U = np.zeros((c, r))
        U[:2] = np.linalg.lstsq(X @ V[:, :2], Y, rcond=None)[0]
        rep = certify_u_step(V, U, X, Y, sizes, 0.0)
        Us = exact_u_step_lstsq(X, V, Y)
        gap = float(exact_objective(V, U, X, Y, None, sizes, 0, 0) - exact_objective_frac(_frac(V), Us, X, Y, None,
                                                                                          sizes, 0, 0))
        rows.append(_row(f"u_step, V column scale {scale:g}, lam2 = 0", rep, gap))
    labels = np.arange(n) % c
    Z = np.eye(c)[labels]
    for scale in (1e-12, 1e-16):
        Xs = X.copy()
        Xs[:, 2] *= scale
        V = np.zeros((d, c))
        keep = [0, 1, 3, 4, 5]
        V[keep] = np.linalg.lstsq(Xs[:, keep], Z, rcond=None)[0]
        rep = certify_representation(V, Xs, Z, sizes, 0.0)
        Vs = exact_lstsq(Xs, Z)
        gap = float(exact_objective(V, None, Xs, None, Z, sizes, 0, 0)
                    - exact_objective_frac(Vs, None, Xs, None, Z, sizes, 0, 0))
        rows.append(_row(f"representation, X column scale {scale:g}, lam1 = 0", rep, gap))
        U = rng.standard_normal((c, r))
        rep = certify_v_step(V, U, Xs, Y, Z, sizes, 0.0, 0.0)
        Vs = exact_v_step_lstsq(Xs, Y, Z, U)
        gap = float(exact_objective(V, U, Xs, Y, Z, sizes, 0, 0) - exact_objective_frac(Vs, _frac(U), Xs, Y, Z,
                                                                                       sizes, 0, 0))
        rows.append(_row(f"v_step, X column scale {scale:g}, lam = 0", rep, gap))


def case_histograms_centred(rows):
    """Failure 1 on data shaped like the package's: normalised histograms, centred (fit_intercept)."""
    rng = np.random.default_rng(1)
    n, sizes, c, r = 40, (4, 3), 3, 2
    labels = np.arange(n) % c
    X = np.hstack([rng.dirichlet(np.ones(s), size=n) for s in sizes])  # each modality sums to 1
    X = X - X.mean(0)
    Z = np.eye(c)[labels]
    Z = Z - Z.mean(0)
    Y = X @ rng.standard_normal((sum(sizes), r)) + 0.1 * rng.standard_normal((n, r))
    Y = Y - Y.mean(0)
    V = np.linalg.lstsq(X, Z, rcond=None)[0]
    rep = certify_representation(V, X, Z, sizes, 0.0)
    Vs = exact_lstsq(X, Z)
    gap = float(exact_objective(V, None, X, None, Z, sizes, 0, 0) - exact_objective_frac(Vs, None, X, None, Z,
                                                                                       sizes, 0, 0))
    rows.append(_row("representation, centred histograms, lam1 = 0 (lstsq point)", rep, gap))
    U = np.linalg.lstsq(X @ V, Y, rcond=1e-10)[0]
    rep = certify_u_step(V, U, X, Y, sizes, 0.0)
    Us = exact_u_step_lstsq(X, V, Y)
    gap = float(exact_objective(V, U, X, Y, None, sizes, 0, 0) - exact_objective_frac(_frac(V), Us, X, Y, None,
                                                                                      sizes, 0, 0))
    rows.append(_row("u_step, centred histograms, lam2 = 0 (lstsq point)", rep, gap))


def case_conditioning(rows):
    """Failure 2: the rounding allowance must grow with cond(X)."""
    rng = np.random.default_rng(2)
    n, d, c = 30, 6, 3
    sizes = (3, 3)
    Z = np.eye(c)[np.arange(n) % c]
    for e in (4, 6, 7):
        X = rng.standard_normal((n, d)) * np.logspace(-e, e, d)
        V = np.linalg.lstsq(X, Z, rcond=None)[0]
        rep = certify_representation(V, X, Z, sizes, 0.0)
        Vs = exact_lstsq(X, Z)
        gap = float(exact_objective(V, None, X, None, Z, sizes, 0, 0) - exact_objective_frac(Vs, None, X, None, Z,
                                                                                           sizes, 0, 0))
        rows.append(_row(f"representation, column scales 1e-{e}..1e+{e} (cond {np.linalg.cond(X):.1e})", rep, gap))
        Vp = V * (1 + 1e-2 * rng.standard_normal(V.shape))  # a point well away from the optimum
        rep = certify_representation(Vp, X, Z, sizes, 0.0)
        gap = float(exact_objective(Vp, None, X, None, Z, sizes, 0, 0) - exact_objective_frac(Vs, None, X, None, Z,
                                                                                            sizes, 0, 0))
        rows.append(_row(f"representation, column scales 1e-{e}..1e+{e}, perturbed 1e-2", rep, gap))


def case_overflow(rows):
    """Failure 3: overflow in the secular equation and in the spectral norm; NaN objectives."""
    gam, val = ball_constrained_lstsq(np.array([[3e100, 4e100]]), np.eye(2), 1e100)
    rows.append({"case": "ball_constrained_lstsq([[3e100, 4e100]], I, 1e100)", "norm_Gamma": float(np.linalg.norm(gam)),
                 "value": float(val), "sound": bool(np.linalg.norm(gam) <= 1 + 1e-12)})
    rng = np.random.default_rng(3)
    n, d, c, r, sizes = 12, 4, 2, 2, (2, 2)
    X = rng.standard_normal((n, d))
    Y = rng.standard_normal((n, r))
    Z = np.eye(c)[np.arange(n) % c]
    U = rng.standard_normal((c, r))
    rep, err = _safe(lambda: certify_v_step(np.zeros((d, c)), U, 1e155 * X, Y, Z, sizes, 0.1, 0.1))
    rows.append({"case": "v_step, sigma_max(X) = 1e155", "outcome": err or f"bound {rep.bound:.3g}, ok {rep.ok}",
                 "sound": bool(err.startswith("DataError") if err else not rep.ok or np.isfinite(rep.bound))})
    Vbig = np.full((d, c), 1e160)
    rep, err = _safe(lambda: certify_v_step(Vbig, U, X, Y, Z, sizes, 0.0, 0.0))
    rows.append({"case": "v_step, V entries 1e160, lam = 0 (F overflows)",
                 "outcome": err or f"bound {rep.bound:.3g}, ok {rep.ok}",
                 "sound": bool(err.startswith("DataError") if err else not rep.ok)})
    # The same V-step scaled jointly by 1e100 (Z, Y, λ -> 1e100·, so V -> 1e100·V and F -> 1e200·F):
    # a zero block of VU makes the dual use ball_constrained_lstsq on entries of order 1e100.
    V = rng.standard_normal((d, c))
    V[:2] = 0.0
    s = 1e100
    rep1 = certify_v_step(V, U, X, Y, Z, sizes, 0.0, 30.0)
    rep2, err = _safe(lambda: certify_v_step(s * V, U, X, s * Y, s * Z, sizes, 0.0, 30.0 * s))
    rows.append({"case": "v_step scaled by 1e100 (bound / 1e200 vs unscaled bound)",
                 "unscaled_bound": rep1.bound, "scaled_bound_over_1e200": (rep2.bound / s**2) if rep2 else err,
                 # A DataError at the entry point (data too large to square) is also a correct answer.
                 "sound": bool(err.startswith("DataError") if rep2 is None else
                               abs(rep2.bound / s**2 - rep1.bound) <= 1e-6 * rep1.bound)})


def case_units(rows):
    """Failure 4: ok must not depend on the units (Y of order 1e-4)."""
    rng = np.random.default_rng(4)
    n, d, c, r, sizes = 50, 4, 2, 1, (2, 2)
    X = rng.standard_normal((n, d))
    V = rng.standard_normal((d, c))
    Y = 3e-5 * (X @ V @ rng.standard_normal((c, r)) + 3.0 * rng.standard_normal((n, r)))
    U = np.zeros((c, r))
    rep = certify_u_step(V, U, X, Y, sizes, 0.0)
    Us = exact_u_step_lstsq(X, V, Y)
    fu = exact_objective(V, U, X, Y, None, sizes, 0, 0)
    gap = float(fu - exact_objective_frac(_frac(V), Us, X, Y, None, sizes, 0, 0))
    rows.append(_row(f"u_step, Y of order 1e-4, U = 0 ({100 * gap / float(fu - gap):.0f}% above the optimum)",
                     rep, gap))


def case_rank_deficient_v(rows):
    """Issue 9: a V with an exactly zero modality block (rank 1 < c = 2), at fast's U-step solution
    and at a perturbed point; the witness is the best of fast's and Clarabel's solutions."""
    from convexterrain.solvers import solve_u_step

    V = np.array([[0.0, 0.0], [-0.31630016, 0.41163054]])
    X = np.array([[0.15391422, -0.2496284], [0.78398138, 0.19822169], [-0.65574635, 0.68327838],
                  [1.59630794, 1.78962608]])
    Y = np.array([[0.04132598], [-2.32503077], [-0.21879166], [-1.24591095]])
    lam2, sizes = 0.10674695209313681, (1, 1)
    sols = [solve_u_step(X, Y, V, sizes, lam2, solver=k) for k in ("fast", "clarabel")]
    f = lambda Uc: exact_objective(V, Uc, X, Y, None, sizes, 0.0, lam2)  # noqa: E731
    fw = min(f(Uc) for Uc in sols)
    for label, U in (("fast's solution", sols[0]), ("perturbed 1e-3", sols[0] + 1e-3)):
        rep = certify_u_step(V, U, X, Y, sizes, lam2, rtol=1e-8)
        rows.append(_row(f"u_step, V with a zero modality block (rank 1 < c = 2), {label}", rep, float(f(U) - fw)))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="verification/results/soundness.json")
    a = ap.parse_args(argv)
    rows: list[dict] = []
    for case in (case_small_directions, case_histograms_centred, case_conditioning, case_overflow, case_units,
                 case_rank_deficient_v):
        try:
            case(rows)
        except DataError as exc:
            rows.append({"case": case.__name__, "outcome": f"DataError: {exc}", "sound": True})
    for r in rows:
        keys = [k for k in ("bound", "exact_gap", "ok", "reason", "outcome", "norm_Gamma", "unscaled_bound",
                            "scaled_bound_over_1e200") if k in r and r[k] != ""]
        figs = ", ".join(f"{k} {r[k]:.10g}" if isinstance(r[k], float) else f"{k} {r[k]}" for k in keys)
        print(f"{'SOUND' if r['sound'] and not r.get('wrongly_ok') else 'WRONG'}  {r['case']}: {figs}")
    ok = all(r["sound"] and not r.get("wrongly_ok") for r in rows)
    write_json_atomic(a.out, {"script": "verification/check_certificate_soundness.py", "ok": ok, "rows": rows,
                              "versions": versions()})
    print(f"\n{'all sound' if ok else 'UNSOUND rows above'}; report written to {a.out}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
