"""``convexterrain verify`` on its default problem: a real verdict within the default budget."""

from __future__ import annotations

import json

from convexterrain.cli import main


def test_default_verify_reaches_a_verdict(capsys):
    """The default run completes: PASS (a FAIL would be a defect found; INCOMPLETE was the old defect).

    Before, ``partial_optimum[alternating]`` ran out of its share of the 22 s (the conic alternation
    needs about 100 iterations from Algorithm 1's start) and the run ended INCOMPLETE.
    """
    code = main(["verify", "--json"])
    rep = json.loads(capsys.readouterr().out)
    assert rep["verdict"] == "PASS" and code == 0, [c for c in rep["checks"] if c["verdict"] != "PASS"]
    rows = {c["check"]: c for c in rep["checks"]}
    # fast is in the default solvers, certified by the suite's own certificates, not its gaps
    assert rows["partial_optimum[fast]"]["verdict"] == "PASS"
    # the conic alternation starts from the earlier solver with the lowest F (fast's, by 1.7e-7 below mm's)
    alt = rows["partial_optimum[alternating]"]
    assert alt["verdict"] == "PASS" and "warm-started from fast's final point" in alt["figures"]
    assert "alternating (from fast)" in rows["agreement[full problem]"]["figures"]
    assert rep["params"]["v_step_backward_error"] == "measured on X"
    budget = rep["budget"]
    assert budget["seconds"] == 22.0
    assert {c["what"] for c in budget["calls"]} >= {"mm", "fast", "alternating", "V-step clarabel", "Eq. (3) clarabel"}
