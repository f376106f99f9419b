"""The shipped tuned gains (issue #15 item 5), checked by real walks (docs/walker.md §13).

Each check is a real simulation of the walker with the shipped ``tuned`` gain set; the walks are
shared through module fixtures so the file runs in about a minute once Numba's caches are warm.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from myotendon.control.gh2010 import GAIN_NAMES, GAIN_SETS, load_gains
from myotendon.optimize.scenario import load_scenario
from myotendon.walker import robustness as rb


@pytest.fixture(scope="module")
def tuned():
    return load_gains("tuned")


@pytest.fixture(scope="module")
def checks(tuned):
    return {c.name: c for c in rb.checks(tuned)}


def test_the_tuned_set_is_shipped_beside_the_published_ones(tuned):
    assert set(GAIN_SETS) >= {"2006", "paper", "tuned"}
    assert set(tuned) == set(GAIN_NAMES)
    assert tuned != load_gains("2006")


def test_the_scenario_that_found_it_is_shipped_and_starts_from_2006():
    from importlib import resources

    path = Path(str(resources.files("myotendon.data").joinpath("scenarios/walker_tuned.toml")))
    sc = load_scenario(path)
    start = load_gains("2006")
    assert sc.problem == "walker" and sc.settings["gains"] == "2006"
    for p in sc.parameters.parameters:
        assert p.start == pytest.approx(start[p.name]), p.name
    names = [n for n, _ in sc.subscenarios]
    assert {"push_forward", "push_backward", "dt_2.5ms", "noise_1"} <= set(names)


def test_it_walks_300_s_on_geyers_ground_at_a_walking_speed(checks):
    assert checks["long"].passed, checks["long"].detail


@pytest.mark.parametrize("variant", sorted(rb.VARIANTS))
def test_it_walks_60_s_in_each_variant(checks, variant):
    c = checks[f"variant {variant}"]
    assert c.passed, c.detail


def test_it_survives_90_percent_of_20_noise_draws_on_every_gain(checks):
    assert checks["noise"].passed, checks["noise"].detail


@pytest.mark.parametrize("force", [rb.PUSH_FORCE, -rb.PUSH_FORCE])
def test_it_survives_a_200_N_push_on_the_trunk(checks, force):
    c = checks[f"push {force:+g} N"]
    assert c.passed, c.detail


def test_its_gait_is_converged_in_dt(checks):
    c = checks["converged"]
    assert c.passed, c.detail
