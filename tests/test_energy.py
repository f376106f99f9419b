"""Metabolic energy (issue #11): Wang 2012 by hand, parameters, energies of a run."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from myotendon import energy, mtu_forces, simulate
from myotendon.errors import ParameterError
from myotendon.presets import geyer_herr_2010


def _wang_by_hand(mass, lam, u, a, l_norm, v, f_act, f_se):
    """Wang 2012 as SCONE writes it, term by term, in plain Python."""
    g = 0.5 if l_norm < 0.5 else l_norm if l_norm < 1.0 else 3.0 - 2.0 * l_norm if l_norm < 1.5 else 0.0
    heat_a = mass * (40 * lam * math.sin(math.pi * u / 2) + 133 * (1 - lam) * (1 - math.cos(math.pi * u / 2)))
    heat_m = mass * g * (74 * lam * math.sin(math.pi * a / 2) + 111 * (1 - lam) * (1 - math.cos(math.pi * a / 2)))
    heat_s = 0.25 * f_se * -v if v < 0 else 0.0
    work = f_act * -v if v < 0 else 0.0
    return heat_a, heat_m, heat_s, work


@pytest.mark.parametrize("u,a,l_norm,v", [
    (0.0, 0.0, 1.0, 0.0), (1.0, 1.0, 1.0, -0.3), (0.3, 0.8, 0.45, -0.05), (0.9, 0.2, 0.75, 0.2),
    (0.5, 0.5, 1.2, -0.8), (1.0, 0.6, 1.5, 0.0), (0.2, 0.9, 1.7, -0.1),
])
def test_wang2012_matches_the_formulas(gh2010, u, a, l_norm, v):
    sol = gh2010.select(["SOL"])
    mp = energy.MetabolicParams.for_muscles(sol)
    mass, lam = 4000.0 / 0.25e6 * 1059.7 * 0.04, 0.81
    assert mp.mass[0] == pytest.approx(mass, rel=1e-15) and mp.slow_twitch[0] == lam
    f_act, f_pas, f_se = 2100.0, 150.0, 2300.0
    r = energy.rates("wang2012", sol, mp, u=u, a=a, l_ce=l_norm * 0.04, v_ce=v, f_active=f_act,
                     f_passive=f_pas, f_tendon=f_se)
    want = _wang_by_hand(mass, lam, u, a, l_norm, v, f_act, f_se)
    for name, w in zip(("activation", "maintenance", "shortening", "work"), want):
        assert r[name][0] == pytest.approx(w, rel=1e-12, abs=1e-12), name
    assert r["total"][0] == pytest.approx(sum(want), rel=1e-12)


def _sin_versin_exact(x):
    """``(sin x, 1 - cos x)`` of the double ``x`` by their Taylor series in 50-digit decimals."""
    from decimal import Decimal, localcontext

    with localcontext() as ctx:
        ctx.prec = 50
        x = Decimal(x)
        z = x * x
        term, s, k = x, x, 1
        while abs(term) > Decimal(10) ** -45 * abs(s):
            term = -term * z / ((2 * k) * (2 * k + 1))
            s, k = s + term, k + 1
        term, v, k = z / 2, z / 2, 2
        while v and abs(term) > Decimal(10) ** -45 * abs(v):
            term = -term * z / ((2 * k - 1) * (2 * k))
            v, k = v + term, k + 1
        return float(s), float(v)


def test_wang2012_sine_and_versine_are_the_c_librarys_to_a_few_ulp():
    # the Wang kernel's sin(pi u / 2) and 1 - cos(pi u / 2) are polynomials (so the meter's
    # loop vectorizes); over u in [0, 1] they must be what the C library gives, and the versine
    # must not cancel where 1 - cos does (small u)
    from myotendon._jit import kernel
    from myotendon.energy.wang2012 import HALF_PI, sin_versin_half_pi

    @kernel(cache=False)
    def over(u, s, v):
        for i in range(u.shape[0]):
            s[i], v[i] = sin_versin_half_pi(u[i])

    rng = np.random.default_rng(11)
    edges = [0.0, 5e-324, 1e-300, 1e-12, 1e-8, 0.25, 0.5, np.nextafter(0.5, 0.0),
             np.nextafter(0.5, 1.0), 0.75, np.nextafter(1.0, 0.0), 1.0]
    u = np.concatenate([np.linspace(0.0, 1.0, 100_001), rng.random(100_000), edges])
    s, v = np.empty_like(u), np.empty_like(u)
    over(u, s, v)
    ref_sin = np.array([math.sin(HALF_PI * x) for x in u])
    assert np.all(np.abs(s - ref_sin) <= 2.0 * np.spacing(np.abs(ref_sin)))
    assert np.all((s >= 0.0) & (s <= 1.0) & (v >= 0.0) & (v <= 1.0))
    assert (s[-1], v[-1], s[-12], v[-12]) == (1.0, 1.0, 0.0, 0.0)
    # the versine against an exact one, down to tiny u where 1 - cos(x) is 0 or one ulp of 1
    few = np.concatenate([rng.random(400), 10.0 ** -rng.uniform(0.0, 300.0, 200), edges])
    s, v = np.empty_like(few), np.empty_like(few)
    over(few, s, v)
    exact = np.array([_sin_versin_exact(HALF_PI * x) for x in few])
    assert np.all(np.abs(s - exact[:, 0]) <= 2.0 * np.spacing(np.abs(exact[:, 0])))
    assert np.all(np.abs(v - exact[:, 1]) <= 4.0 * np.spacing(np.abs(exact[:, 1])))
    small = few < 1e-4
    assert np.any(np.abs((1.0 - np.cos(HALF_PI * few[small])) - exact[small, 1])
                  > 1e6 * np.spacing(exact[small, 1]))  # what the C library's 1 - cos gives


def test_wang2012_differs_from_bhargava_where_scone_does(gh2010):
    """Maintenance from activation (Bhargava: excitation), shortening heat from the tendon force
    (Bhargava: active + passive fibre force), positive work only, no heat floor, 1.51 W/kg basal."""
    sol = gh2010.select(["SOL"])
    mp = energy.MetabolicParams.for_muscles(sol)
    state = dict(u=1.0, a=0.2, l_ce=0.04, f_active=1000.0, f_passive=100.0, f_tendon=1500.0)
    w = energy.rates("wang2012", sol, mp, v_ce=-0.1, **state)
    b = energy.rates("bhargava2004", sol, mp, v_ce=-0.1, **state)
    assert w["activation"][0] == pytest.approx(b["activation"][0], rel=1e-14)
    assert w["maintenance"][0] < 0.5 * b["maintenance"][0]
    assert w["shortening"][0] == pytest.approx(0.25 * 1500.0 * 0.1)
    assert b["shortening"][0] == pytest.approx(0.25 * 1100.0 * 0.1)
    w_len = energy.rates("wang2012", sol, mp, v_ce=0.1, **state)
    b_len = energy.rates("bhargava2004", sol, mp, v_ce=0.1, **state)
    assert w_len["work"][0] == 0.0 and b_len["work"][0] == pytest.approx(-100.0)
    rest = dict(u=0.0, a=0.0, l_ce=0.04, v_ce=0.0, f_active=0.0, f_passive=0.0)
    assert energy.rates("wang2012", sol, mp, **rest)["total"][0] == 0.0
    assert energy.rates("bhargava2004", sol, mp, **rest)["total"][0] == pytest.approx(mp.mass[0])
    assert energy.basal_rate(energy.wang2012(), 80.0) == pytest.approx(120.8)
    assert energy.basal_rate(energy.bhargava2004(), 80.0) == pytest.approx(96.0)


def test_metabolic_params_masses_and_errors(gh2010):
    mp = energy.MetabolicParams.for_muscles(gh2010)
    want = {"SOL": 0.68, "TA": 0.20, "GAS": 0.32, "VAS": 2.03, "HAM": 1.27, "GLU": 0.70, "HFL": 0.93}
    assert dict(zip(mp.names, np.round(mp.mass, 2).tolist())) == want
    assert mp.slow_twitch.tolist() == [0.81, 0.70, 0.54, 0.50, 0.44, 0.50, 0.50]
    two = energy.MetabolicParams.for_muscles(gh2010.select(["VAS", "SOL"]), specific_tension=0.5e6,
                                              density={"SOL": 2119.4}, mass={"VAS": 3.0})
    assert two.mass.tolist() == [3.0, pytest.approx(4000 / 0.5e6 * 2119.4 * 0.04)]
    for kwargs, text in [({"slow_twitch": -0.1}, "slow_twitch must be in [0, 1]"),
                         ({"specific_tension": 0.0}, "specific_tension must be in (0, inf) [Pa]"),
                         ({"density": [1.0, 2.0]}, "density must be a number or have shape (7,)"),
                         ({"mass": {"VSA": 1.0}}, "did you mean 'VAS'"),
                         ({"mass": {"VAS": -1.0}}, "muscle 'VAS': mass must be in (0, inf) [kg], got -1.0"),
                         ({"activation_fast": float("nan")}, "activation_fast must be in [0, inf)")]:
        with pytest.raises(ParameterError, match=re.escape(text)):
            energy.MetabolicParams.for_muscles(gh2010, **kwargs)


def test_model_options_are_checked():
    with pytest.raises(ParameterError, match="did you mean 'aerobic_factor'"):
        energy.umberger2010(aerobic=1.0)
    with pytest.raises(ParameterError, match="include_negative_mechanical_work must be True or False, got 1"):
        energy.bhargava2004(include_negative_mechanical_work=1)
    with pytest.raises(ParameterError, match="muscle_effort_scaling_factor must be in"):
        energy.bhargava2004(muscle_effort_scaling_factor=2.0)
    with pytest.raises(ParameterError, match="curve_x must be at least two strictly increasing"):
        energy.bhargava2004(curve_x=[0.0, 1.0, 0.5], curve_y=[1.0, 1.0, 1.0])
    with pytest.raises(ParameterError, match="model must be one of"):
        energy.model("margaria")


def test_umberger_recruitment_stays_finite_where_opensim_divides_zero_by_zero(gh2010):
    vas = gh2010.select(["VAS"])
    mp = energy.MetabolicParams.for_muscles(vas, slow_twitch=0.0)
    r = energy.rates("umberger2010", vas, mp, u=1e-9, a=0.0, l_ce=0.08, v_ce=-0.1, f_active=1.0,
                     f_passive=0.0, f_l=1.0)
    assert all(np.isfinite(v).all() for v in r.values())


def test_trajectory_energy_of_a_held_contraction(gh2010):
    """A muscle held isometric at full excitation: constant rates, so the energy is rate x time;
    the basal rate counts once per body; cost of transport divides by mass and distance."""
    vas = gh2010.select(["VAS"])
    tr = simulate(vas, duration=0.4, dt=1e-3, l_mtu=0.31, u=1.0, a0=1.0)
    e = energy.trajectory_energy(tr, vas, "bhargava2004", body_mass=80.0)
    steady = e.rates["total"][-1, 0]
    assert np.allclose(e.rates["total"][200:, 0], steady, rtol=1e-9)
    assert e.energy["total"][0] == pytest.approx(np.trapezoid(e.rates["total"][:, 0], tr.t), rel=1e-12)
    assert e.total_energy == pytest.approx(e.energy["total"][0] + 96.0 * 0.4, rel=1e-12)
    assert e.average_power == pytest.approx(e.total_energy / 0.4)
    assert e.cost_of_transport(2.0) == pytest.approx(e.total_energy / 160.0)
    no_body = energy.trajectory_energy(tr, vas, "bhargava2004")
    assert no_body.basal == 0.0
    with pytest.raises(ParameterError, match="needs a body_mass"):
        no_body.cost_of_transport(1.0)
    with pytest.raises(ParameterError, match="missing"):
        energy.trajectory_energy(simulate(vas, 0.01, 1e-3, 0.31, 1.0, record=["f_se"]), vas)


def test_shortening_costs_more_than_lengthening(gh2010):
    """Heat against velocity: Bhargava's shortening heat is 0.25 F (-v) while shortening (F the
    fibre force, which falls with speed) and 0 while lengthening (unless it makes up for negative
    work, forbid_negative_total_power); Umberger's lengthening heat is positive."""
    vas = gh2010.select(["VAS"])
    mp = energy.MetabolicParams.for_muscles(vas)
    v = np.linspace(-0.9, 0.9, 19)[:, None]
    state = dict(u=1.0, a=1.0, l_mtu=0.08 + 0.23 * 1.04, l_ce=0.08, v_ce=v)
    b = energy.state_rates(energy.bhargava2004(forbid_negative_total_power=False), vas, mp, **state)
    s = b["shortening"][:, 0]
    clamped = energy.state_rates("bhargava2004", vas, mp, **state)
    assert np.all(clamped["total"] >= 0.0) and np.all(clamped["shortening"][v[:, 0] > 0.1] > 0)
    fibre = np.array([sum(w * mtu_forces(vas, l_mtu=state["l_mtu"], l_ce=0.08, v_ce=x, a=1.0)[k][0]
                          for w, k in ((1, "f_ce"), (1, "f_pe"), (-1, "f_be"))) for x in v[:, 0]])
    assert np.allclose(s, np.where(v[:, 0] <= 0, 0.25 * fibre * -v[:, 0], 0.0),
                       rtol=1e-12, atol=1e-12)
    assert np.all(s[v[:, 0] < 0] > 0)
    u = energy.state_rates("umberger2010", vas, mp, **state)
    assert np.all(u["shortening"][v[:, 0] > 0, 0] > 0)


# --- energy metered inside the standalone loop --------------------------------------------------


@pytest.mark.parametrize("name", ["wang2012", "bhargava2004", "umberger2010"])
def test_simulate_meter_equals_the_trajectory_integral(name):
    from myotendon import simulate
    from myotendon.energy.meter import energy_meter
    from myotendon.presets import geyer_herr_2010

    ms = geyer_herr_2010().select(["SOL", "VAS", "TA"])
    dt = 1e-3
    u = lambda t: np.clip(0.1 + 0.8 * np.sin(2 * np.pi * 3.0 * t + np.arange(3)), 0.0, 1.0)
    l_mtu = lambda t: ms.l_opt + ms.l_slack + 0.01 * np.sin(2 * np.pi * 2.0 * t)
    every_step = simulate(ms, 0.3, dt, l_mtu, u, meter=energy_meter(name, ms, dt))
    after = energy.trajectory_energy(every_step, ms, name)
    for term, joules in after.energy.items():
        np.testing.assert_allclose(every_step.energy.energy[term], joules, rtol=1e-10, atol=1e-12)
    sparse = simulate(ms, 0.3, dt, l_mtu, u, every=37, meter=energy_meter(name, ms, dt))
    for term in after.energy:  # the meter counts every step whatever is recorded
        assert np.array_equal(sparse.energy.energy[term], every_step.energy.energy[term]), term
    assert sparse.energy.duration == pytest.approx(0.3)


def test_simulate_meter_is_checked():
    from myotendon import simulate
    from myotendon.energy.meter import energy_meter
    from myotendon.presets import geyer_herr_2010

    ms = geyer_herr_2010().select(["SOL"])
    with pytest.raises(ParameterError, match="dt=0.001"):
        simulate(ms, 0.01, 5e-4, 0.3, 0.5, meter=energy_meter("wang2012", ms, 1e-3))
    with pytest.raises(ParameterError, match="reference"):
        simulate(ms, 0.01, 1e-3, 0.3, 0.5, method="reference", meter=energy_meter("wang2012", ms, 1e-3))
    assert simulate(ms, 0.01, 1e-3, 0.3, 0.5).energy is None
