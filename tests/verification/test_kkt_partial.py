"""KKT residuals localise a perturbed modality; partial optimality certifies both blocks."""

from __future__ import annotations

import numpy as np
import pytest

from convexterrain import verification as cv
from convexterrain.solvers import solve, solve_v_step
from convexterrain.tral import TRALProblem


@pytest.mark.parametrize("lam", [0.1, 1.0])
def test_kkt_names_the_perturbed_modality(inst, lam):
    X, Y, Z, s, U = inst
    V = solve_v_step(X, Y, Z, U, s, lam, lam, solver="mm")
    names = ["hog", "lbp", "imu", "var"]
    rep = cv.kkt_v_step(V, U, X, Y, Z, s, lam, lam, names=names)
    assert rep.ok, rep.summary
    rng = np.random.default_rng(0)
    edges = np.cumsum((0,) + tuple(s))
    for j in range(len(s)):
        Vp = V.copy()
        blk = Vp[edges[j]:edges[j + 1]]
        Vp[edges[j]:edges[j + 1]] = blk + 1e-2 * np.linalg.norm(V) / np.sqrt(V.size) * rng.standard_normal(blk.shape)
        rp = cv.kkt_v_step(Vp, U, X, Y, Z, s, lam, lam, names=names)
        assert rp.violating == [names[j]], rp.summary
        assert rp.worst == names[j]
        assert names[j] in rp.summary


def test_kkt_smooth_newton_fallback_localises(inst, monkeypatch):
    from convexterrain.verification import kkt

    monkeypatch.setattr(kkt, "MAX_DENSE", 0)  # the large-problem path: Newton step of the smooth part
    X, Y, Z, s, U = inst
    V = solve_v_step(X, Y, Z, U, s, 0.1, 0.1, solver="mm")
    Vp = V.copy()
    Vp[7:12] *= 1.01  # modality 2
    assert cv.kkt_v_step(Vp, U, X, Y, Z, s, 0.1, 0.1).violating == ["m2"]


def test_partial_optimality_of_solver_results(inst):
    X, Y, Z, s, _ = inst
    prob = TRALProblem.from_arrays(X, Y, Z, s, 0.5, 0.5)
    res = solve(prob, "mm", tol=1e-12, max_iter=3000)
    rep = cv.certify_partial(res.V, res.U, X, Y, Z, s, 0.5, 0.5)
    assert rep.ok, rep.summary
    assert rep.objective == pytest.approx(res.objective)
    paper = solve(prob, "paper")
    rp = cv.certify_partial(paper.V, paper.U, X, Y, Z, s, 0.5, 0.5)
    # Algorithm 1 ignores the behaviour loss in its V-update: its V is far from optimal given U.
    assert not rp.ok and rp.v_step.bound > 1.0
    assert rp.v_step.lower_bound < paper.objective
