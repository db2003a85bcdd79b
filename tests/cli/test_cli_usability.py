"""Help text, exit codes, --debug, and defaults that work together."""

from __future__ import annotations

import argparse

import pytest

from convexterrain import DataError
from convexterrain.cli import SUBCOMMANDS, build_parser, main
from convexterrain.cli.simulate import INSTANCES_PER_RUN
from convexterrain.repro.terrain_dataset import plan_runs
from convexterrain.sim.terrain import TERRAINS


def _subcommands() -> list[str]:
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return list(action.choices)


def test_every_subcommand_has_plain_help_with_an_example(capsys):
    names = _subcommands()
    assert {"fit", "predict", "simulate", "verify", "sweep", "import-bag", "plot"} <= set(names)
    for name in names:
        with pytest.raises(SystemExit) as exc:
            main([name, "--help"])
        assert exc.value.code == 0
        text = capsys.readouterr().out
        assert "``" not in text, name
        assert "example" in text and f"convexterrain {name}" in text, name


def test_subcommand_modules_are_registered():
    assert {"predict", "sweep", "import_bag", "plot"} <= set(SUBCOMMANDS)


def test_bad_usage_exits_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["fit", "--lam1", "abc"])
    assert exc.value.code == 2


@pytest.mark.parametrize("runs", [1, 2, 20])
def test_simulate_default_instances_follow_runs(runs):
    args = build_parser().parse_args(["simulate", "--out", "x.npz", "--runs", str(runs)])
    assert args.instances is None
    # The default the command computes must be one the run plan can satisfy.
    n = INSTANCES_PER_RUN * runs * len(TERRAINS)
    _, tasks, labels, _ = plan_runs(runs_per_terrain=runs, n_instances=n)
    assert sum(len(x) for x in labels) == n
    assert runs != 20 or n == 4000


def test_errors_are_one_line_unless_debug(tmp_path, capsys):
    missing = str(tmp_path / "nope.npz")
    assert main(["predict", missing, "--data", missing]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and "no model file" in err
    with pytest.raises(DataError):
        main(["--debug", "predict", missing, "--data", missing])
    with pytest.raises(DataError):
        main(["predict", missing, "--data", missing, "--debug"])
