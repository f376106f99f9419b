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


def test_the_cost_of_transport_is_the_one_the_walk_meters():
    from myotendon.walker.optimize import cost_of_transport

    kind = problems.get("walker")
    problem = kind.build({**kind.settings, "duration": 9.0}, Path("."))
    res = problem.walk({})
    assert res.metrics["strides"] >= 2
    outcome = problem.evaluate({})
    assert outcome.terms["cost_of_transport"] == res.metric("cost_of_transport")
    assert cost_of_transport(res) == res.metric("cost_of_transport")


def test_noise_draws_scale_every_gain_within_their_amplitude_and_repeat():
    from myotendon.walker.optimize import perturb_gains

    base = load_gains("2006")
    a, b = perturb_gains(base, 0.05, 7), perturb_gains(base, 0.05, 8)
    assert a == perturb_gains(base, 0.05, 7) and a != b
    ratios = [a[n] / base[n] for n in GAIN_NAMES if base[n] != 0]
    assert all(0.95 <= r <= 1.05 for r in ratios) and len(set(ratios)) == len(ratios)
    with pytest.raises(ParameterError, match="amplitude"):
        perturb_gains(base, 1.5, 1)


def test_a_noise_draw_and_a_finer_step_are_settings_of_the_problem():
    kind = problems.get("walker")
    plain = kind.build({**kind.settings, "duration": 4.0}, Path("."))
    noisy = kind.build({**kind.settings, "duration": 4.0, "gain_noise": 0.05}, Path("."))
    fine = kind.build({**kind.settings, "duration": 9.0, "convergence_dt": 0.0005}, Path("."))
    assert plain.evaluate({}).terms["dt_gap"] == 0.0
    assert noisy.evaluate({}).info["distance"] != plain.evaluate({}).info["distance"]
    gap = fine.evaluate({}).terms["dt_gap"]
    # the published gains walk faster at 0.5 ms than at 1 ms (docs/walker.md §10)
    assert 0.0 < gap < 0.5


def test_dt_gap_is_the_larger_relative_difference_of_speed_and_step_length():
    from types import SimpleNamespace

    from myotendon.walker.optimize import GAP_NO_GAIT, dt_gap

    def walk(speed, step):
        m = {"speed": speed, "step_length": step}
        return SimpleNamespace(metric=lambda name: m[name])

    assert dt_gap(walk(1.0, 0.7), walk(1.1, 0.7)) == pytest.approx(0.1 / 1.1)
    assert dt_gap(walk(1.0, 0.77), walk(1.0, 0.7)) == pytest.approx(0.1)
    assert dt_gap(walk(float("nan"), 0.7), walk(1.0, 0.7)) == GAP_NO_GAIT


def test_the_tuning_scenario_loads_and_names_real_gains():
    from importlib import resources

    path = Path(str(resources.files("myotendon.data").joinpath("scenarios/walker_tuned.toml")))
    sc = load_scenario(path)
    subs = dict(sc.subscenarios)
    assert subs["walk_and_dt_half"]["convergence_dt"] == 0.0005
    assert [p[0] for p in subs["push_forward"]["pushes"]] == [200.0]
    assert [p[0] for p in subs["push_backward"]["pushes"]] == [-200.0]
    assert subs["noise_1"]["gain_noise"] == 0.05 and subs["noise_2"]["noise_seed"] == 2
    assert sc.aggregate == "mean" and sc.weights["time_lost"] >= 10 and sc.weights["dt_gap"] > 0
    start = load_gains("2006")
    for p in sc.parameters.parameters:
        assert p.start == pytest.approx(start[p.name]), p.name
