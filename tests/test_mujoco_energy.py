"""Metabolic energy metered inside the coupled loop (the energy stage of myotendon.mujoco)."""

from __future__ import annotations

import numpy as np
import pytest

import myotendon.mujoco as mm
from myotendon import energy
from myotendon.errors import ParameterError


@pytest.fixture(scope="module")
def arm():
    return mm.load_builtin("planar_arm")


def excitation(t):
    return np.clip(0.2 + 0.7 * np.sin(2 * np.pi * 2.0 * t + np.arange(7)), 0.0, 1.0)


@pytest.mark.parametrize("name", ["wang2012", "bhargava2004", "umberger2010"])
def test_loop_energy_equals_the_trajectory_integral(arm, name):
    res = arm.simulate(0.3, excitation, energy=name, moment_arms=False)
    after = energy.trajectory_energy(res.muscles, arm.muscles, name, body_mass=res.energy.body_mass)
    assert set(res.energy.energy) == set(after.energy)
    for term, joules in after.energy.items():
        np.testing.assert_allclose(res.energy.energy[term], joules, rtol=1e-10, atol=1e-12)
    assert res.energy.duration == pytest.approx(0.3)
    assert res.energy.total_energy == pytest.approx(after.total_energy, rel=1e-10)
    assert np.all(res.energy.energy["total"] > 0.0)
    assert res.energy.basal == pytest.approx(energy.basal_rate(energy.model(name), res.energy.body_mass))


def test_loop_energy_resumes_exactly(arm):
    whole = arm.simulate(0.4, excitation, energy="bhargava2004", moment_arms=False)
    first = arm.simulate(0.2, excitation, energy="bhargava2004", moment_arms=False)
    rest = arm.simulate(0.2, excitation, energy="bhargava2004", moment_arms=False, resume=first)
    for term in whole.energy.energy:
        assert np.array_equal(whole.energy.energy[term], rest.energy.energy[term]), term
    assert rest.energy.duration == whole.energy.duration


def test_compiled_and_python_loops_meter_the_same(arm):
    a = arm.simulate(0.05, excitation, energy="umberger2010", moment_arms=False)
    b = arm.simulate(0.05, excitation, energy="umberger2010", moment_arms=False, loop="python")
    for term in a.energy.energy:
        assert np.array_equal(a.energy.energy[term], b.energy.energy[term]), term


def test_no_energy_unless_asked(arm):
    res = arm.simulate(0.01, 0.3, moment_arms=False)
    assert res.energy is None
    with pytest.raises(ParameterError, match="energy_params given without an energy model"):
        arm.simulate(0.01, 0.3, energy_params=energy.MetabolicParams.for_muscles(arm.muscles))


def test_energy_params_must_match_the_muscles(arm):
    other = energy.MetabolicParams.for_muscles(arm.muscles.select(list(arm.names[:2])))
    with pytest.raises(ParameterError):
        arm.simulate(0.01, 0.3, energy="wang2012", energy_params=other)


def test_a_snapshot_continues_only_with_the_same_metering(arm):
    plain = arm.simulate(0.01, 0.3, moment_arms=False)
    with pytest.raises(ParameterError, match="without an energy model"):
        arm.simulate(0.01, 0.3, energy="wang2012", resume=plain)
    metered = arm.simulate(0.01, 0.3, energy="wang2012", moment_arms=False)
    with pytest.raises(ParameterError, match="with an energy model"):
        arm.simulate(0.01, 0.3, resume=metered)


def test_slow_twitch_fraction_changes_the_heat(arm):
    base = arm.simulate(0.1, 0.6, energy="bhargava2004", moment_arms=False)
    slow = energy.MetabolicParams.for_muscles(arm.muscles, slow_twitch=0.9)
    more_slow = arm.simulate(0.1, 0.6, energy="bhargava2004", energy_params=slow, moment_arms=False)
    # slow fibres cost less activation heat per muscle mass than fast ones (Bhargava 2004)
    assert np.all(more_slow.energy.energy["activation"] < base.energy.energy["activation"])
