"""The walker problem of the optimiser: gains by name, terms of a walk, the shipped scenario."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from myotendon.control.gh2010 import GAIN_NAMES, load_gains
from myotendon.errors import ParameterError
from myotendon.optimize import problems
from myotendon.optimize.scenario import load_scenario


def test_the_walker_problem_is_found_through_its_entry_point():
    kind = problems.get("walker")
    assert kind.name == "walker"
    problem = kind.build({**kind.settings, "duration": 1.0}, Path("."))
    assert problem.parameter_names() == [*GAIN_NAMES, "speed"]
    with pytest.raises(ParameterError, match="did you mean 'G_SOL'"):
        problem.gains({"G_SLO": 1.0})


def test_a_walk_that_falls_loses_time_and_one_that_lasts_does_not():
    kind = problems.get("walker")
    problem = kind.build({**kind.settings, "duration": 3.0}, Path("."))
    good = problem.evaluate({})
    assert good.failure == "" and good.terms["time_lost"] == 0.0
    assert 1.0 < good.info["speed"] < 1.6
    assert 1.0 < good.terms["cost_of_transport"] < 20.0
    # no soleus force feedback: the stance leg gives way and the walker falls
    bad = problem.evaluate({"G_SOL": 0.0, "G_GAS": 0.0, "S0_VAS": 0.0, "G_VAS": 0.0})
    assert bad.failure == ""
    assert bad.terms["time_lost"] > 0.5
    assert all(math.isfinite(v) for v in bad.terms.values())


def test_the_best_gains_are_a_file_walk_reads(tmp_path):
    kind = problems.get("walker")
    problem = kind.build({**kind.settings, "duration": 1.0}, Path("."))
    (path,) = kind.export(problem, {"G_SOL": 1.31, "speed": 1.2}, tmp_path)
    gains = load_gains(path)
    assert gains["G_SOL"] == 1.31 and gains["G_VAS"] == load_gains("2006")["G_VAS"]


def test_the_shipped_walker_scenario_loads_and_names_real_gains():
    from importlib import resources

    path = Path(str(resources.files("myotendon.data").joinpath("scenarios/walker_2006.toml")))
    sc = load_scenario(path)
    assert sc.problem == "walker"
    assert [n for n, _ in sc.subscenarios] == ["walk_10s", "walk_12s", "push_forward"]
    start = load_gains("2006")
    for p in sc.parameters.parameters:
        assert p.start == pytest.approx(start[p.name]), p.name
