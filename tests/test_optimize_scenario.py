"""Scenario files, the problem registry, the ``hold`` problem and ``myotendon optimize``
(issue #10): every name checked against the model with the nearest suggested, sub-scenarios
aggregated by mean or worst case, a problem kind registered from outside optimize/, and the
command's files and exit codes."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from myotendon.errors import ParameterError
from myotendon.optimize import (
    Outcome,
    ProblemKind,
    Term,
    load_scenario,
    optimize,
    read_history,
    register,
    scenario_from_dict,
)
from myotendon.optimize import problems
from myotendon.optimize.cli import optimize as optimize_command
from myotendon.optimize.hold import Hold

BASE = {
    "problem": "hold",
    "settings": {"model": "hanging_mass", "target": {"lift": 0.02}, "duration": 0.3},
    "parameters": {"u0": {"start": 0.1, "low": 0.0, "high": 1.0, "scale": 0.1},
                   "gain.lifter": {"start": 1.0, "low": 0.0, "high": 5.0}},
    "objective": {"terms": {"pose_error": 1.0, "effort": 0.5}},
    "optimizer": {"popsize": 4, "generations": 2, "seed": 3},
}


def _with(**changes):
    doc = {k: (dict(v) if isinstance(v, dict) else v) for k, v in BASE.items()}
    for path, value in changes.items():
        section, _, key = path.partition("__")
        if key:
            doc[section] = {**doc.get(section, {}), key: value}
        else:
            doc[section] = value
    return doc


@pytest.mark.parametrize("doc, message", [
    (_with(problem="hodl"), r"problem 'hodl' is not a known problem kind .*did you mean 'hold'"),
    (_with(settings__duratoin=1.0), r"\[settings\] has unknown setting\(s\) \['duratoin'\].*"
                                    r"did you mean 'duration' for 'duratoin'"),
    (_with(settings__target={"lfit": 0.0}), r"settings.target: 'lfit' is not a hinge or slide "
                                            r"joint of the model \(joints: lift\); did you mean 'lift'"),
    (_with(settings__model="planar_amr"), r"settings.muscles must name the muscle table .*"
                                          r"did you mean 'planar_arm'"),
    (_with(parameters={"u0.lifetr": {"start": 0.1, "low": 0, "high": 1}}),
     r"'u0.lifetr' is not a parameter of problem 'hold' \(21 parameters: gain, l_ref, u0, "
     r"gain.lifter, ...\); did you mean 'u0.lifter'"),
    (_with(parameters={"f_mx.lifter": {"start": 1500, "low": 1000, "high": 2000}}),
     r"did you mean 'f_max.lifter'"),
    (_with(objective={"terms": {"efort": 1.0}}), r"'efort' is not a term of problem 'hold'.*"
                                                 r"did you mean 'effort'"),
    (_with(objective={"terms": {"effort": 0.0}}), r"effort must be a finite, non-zero weight"),
    (_with(objective={"terms": {"effort": 1.0}, "aggregate": "wrost"}),
     r"aggregate must be one of mean, worst, got 'wrost'; did you mean 'worst'"),
    (_with(optimizer__popsiz=4), r"unknown key\(s\) \['popsiz'\].*did you mean 'popsize'"),
    (_with(optimizer__cma={"tolfn": 1.0}), r"'tolfn' is not an option of cma.*'tolfun'"),
    (_with(optimizer__seed=0), r"seed must be an integer >= 1, got 0"),
    (_with(subscenario=[{"name": "a", "strat": {"lift": 0.0}}]),
     r"subscenario 'a' has unknown setting\(s\) \['strat'\].*did you mean 'start'"),
    (_with(subscenario=[{"name": "a"}, {"name": "a"}]), r"subscenario name 'a' appears twice"),
    (_with(subscenario=[{"name": "a,b"}]), r"name must be a text without commas"),
    (_with(parameters={"u0": {"start": 2.0, "low": 0, "high": 1}}),
     r"parameter 'u0': start must be in \[low, high\]"),
])
def test_every_name_and_value_is_checked_with_the_nearest_suggested(doc, message):
    with pytest.raises(ParameterError, match=message):
        scenario_from_dict(doc, "s.toml")


def test_a_scenario_file_reads_relative_paths_from_its_folder(tmp_path):
    from myotendon.mujoco import builtin_paths

    xml, table = builtin_paths("hanging_mass")
    (tmp_path / "m.xml").write_text(xml.read_text())
    (tmp_path / "m.toml").write_text(table.read_text())
    (tmp_path / "s.toml").write_text(
        'problem = "hold"\n[settings]\nmodel = "m.xml"\nmuscles = "m.toml"\nduration = 0.1\n'
        '[parameters]\nu0 = {start = 0.1, low = 0, high = 1}\n'
        '[objective]\nterms = {effort = 1.0}\n')
    sc = load_scenario(tmp_path / "s.toml")
    assert sc.build()[0].model.source == str(tmp_path / "m.xml")
    (tmp_path / "bad.toml").write_text("problem = \n")
    with pytest.raises(ParameterError, match=r"bad.toml: not valid TOML"):
        load_scenario(tmp_path / "bad.toml")


def test_the_objective_weights_terms_and_aggregates_sub_scenarios():
    subs = [{"name": "up", "start": {"lift": 0.0}}, {"name": "down", "start": {"lift": -0.05}}]
    mean = scenario_from_dict(_with(subscenario=subs))
    worst = scenario_from_dict(_with(subscenario=subs, objective={
        "terms": {"pose_error": 1.0, "effort": 0.5}, "aggregate": "worst"}))
    params = {"u0": 0.2, "gain.lifter": 2.0}
    per_sub = []
    for name, settings in mean.subscenarios:
        out = Hold(settings, Path(".")).evaluate(params)
        per_sub.append(out.terms["pose_error"] + 0.5 * out.terms["effort"])
    assert per_sub[0] != per_sub[1]
    m, w = mean.objective()(params), worst.objective()(params)
    assert m.value == pytest.approx(sum(per_sub) / 2, rel=1e-15)
    assert w.value == max(per_sub)
    assert m.terms["objective:up"] == per_sub[0] and m.terms["objective:down"] == per_sub[1]
    assert mean.objective().terms == ("pose_error", "effort", "objective:up", "objective:down")


def test_hold_parameters_reach_the_simulation():
    sc = scenario_from_dict(BASE)
    problem = sc.build()[0]
    base = problem.simulate({})
    assert np.all(base.muscles.u[1:] == pytest.approx(0.05))  # the u0 setting, gain 0
    held = problem.simulate({"u0": 0.3})
    assert held.muscles.u[1:].min() >= 0.3
    strong = problem.simulate({"u0": 0.3, "f_max.lifter": 3000.0})
    assert strong.qpos[-1, 0] > held.qpos[-1, 0]  # a stronger muscle lifts the mass higher
    moved = problem.simulate({"start.lift": 0.05})
    assert moved.qpos[0, 0] == 0.05
    with pytest.raises(ParameterError, match="did you mean 'u0'"):
        problem.simulate({"uo": 0.1})


def test_a_diverging_candidate_fails_with_the_simulations_message():
    sc = scenario_from_dict(_with(settings__dt=0.05, settings__duration=3.0))
    score = sc.objective()({"u0": 0.05, "gain.lifter": 0.0})
    assert score.failure.startswith("diverged at t = 0.5 s: the tension of muscle 'lifter'"), (
        score.failure)
    assert math.isnan(score.value)


# --- the registry: a problem kind from outside optimize/ --------------------------------------


class _Quadratic:
    """A problem kind as another room would register one (the walker does the same)."""

    def __init__(self, settings, base):
        self.target = settings["target"]

    def parameter_names(self):
        return ["x", "y"]

    def terms(self):
        return [Term("distance", "m", "distance to the target")]

    def evaluate(self, params):
        d = math.hypot(params.get("x", 0.0) - self.target, params.get("y", 0.0))
        return Outcome({"distance": d})


QUADRATIC = ProblemKind("quadratic", "a point to a target", {"target": 1.0}, _Quadratic)


def test_a_problem_kind_registers_without_editing_optimize(tmp_path):
    doc = {"problem": "tests_quadratic", "settings": {"target": 0.5},
           "parameters": {"x": {"start": 0.0, "low": -2.0, "high": 2.0}},
           "objective": {"terms": {"distance": 1.0}},
           "optimizer": {"popsize": 6, "generations": 15}}
    with pytest.raises(ParameterError, match="not a known problem kind"):
        scenario_from_dict(doc)
    register(ProblemKind("tests_quadratic", "a point to a target", {"target": 1.0}, _Quadratic))
    try:
        res = optimize(scenario_from_dict(doc), tmp_path / "a", workers=0, progress=False,
                       report=False)
        assert abs(res.best["x"] - 0.5) < 0.05
    finally:
        del problems.PROBLEMS["tests_quadratic"]
    # by import path, as a scenario may name it (the workers import it the same way)
    doc["problem"] = f"{__name__}:QUADRATIC"
    res = optimize(scenario_from_dict(doc), tmp_path / "b", workers=1, progress=False,
                   report=False)
    assert abs(res.best["x"] - 0.5) < 0.05


# --- the command --------------------------------------------------------------------------------


def test_the_command_writes_logs_best_figure_and_page_and_refuses_to_overwrite(tmp_path):
    scenario = tmp_path / "s.toml"
    scenario.write_text(
        'problem = "hold"\ndescription = "mass"\n[settings]\nmodel = "hanging_mass"\n'
        'duration = 0.3\ntarget = {lift = 0.02}\n[parameters]\n'
        'u0 = {start = 0.1, low = 0, high = 1, scale = 0.1}\n'
        'gain = {start = 1, low = 0, high = 5}\n'
        '[objective]\nterms = {pose_error = 1.0, effort = 0.5}\n'
        '[optimizer]\npopsize = 4\ngenerations = 3\n')
    out = tmp_path / "run"
    res = CliRunner().invoke(optimize_command, [str(scenario), "--out", str(out),
                                                "--workers", "0", "--seed", "2"])
    assert res.exit_code == 0, res.output
    lines = [ln for ln in res.output.splitlines() if ln.startswith("gen ")]
    assert len(lines) == 3 and all(" eval/s  left " in ln for ln in lines), res.output
    assert lines[0].startswith("gen 1/3  best ") and " sigma " in lines[0]
    for name in ("generations.csv", "generations.json", "evaluations.csv", "evaluations.json",
                 "best.toml", "state.pkl", "convergence.png", "best_run.png", "index.html"):
        assert (out / name).is_file(), name
    h = read_history(out)
    assert h.meta["seed"] == 2 and h.meta["units"]["term:pose_error"] == "rad"
    assert h.x.shape == (12, 2)
    page = (out / "index.html").read_text()
    assert "convergence.png" in page and "best_run.png" in page and "u0" in page
    import tomllib

    best = tomllib.loads((out / "best.toml").read_text())["parameters"]
    assert best["u0"] == h.x[np.argmin(h.f), 0]

    again = CliRunner().invoke(optimize_command, [str(scenario), "--out", str(out),
                                                  "--workers", "0"])
    assert again.exit_code == 2 and "holds a run already" in again.output
    other_seed = CliRunner().invoke(optimize_command, [str(scenario), "--out", str(out),
                                                       "--workers", "0", "--resume"])
    assert other_seed.exit_code == 2 and "another search" in other_seed.output
    bad = CliRunner().invoke(optimize_command, [str(tmp_path / "none.toml"), "--out",
                                                str(tmp_path / "x")])
    assert bad.exit_code == 2 and "none.toml" in bad.output


def test_the_shipped_scenario_is_valid():
    from myotendon.optimize.cli import SCENARIOS, scenario_path

    for name in SCENARIOS:
        sc = load_scenario(scenario_path(name))
        assert len(sc.parameters) >= 2 and len(sc.subscenarios) >= 1
