"""Tests of ``myotendon.simulate``: inputs, outputs, determinism and the issue's robustness sweep."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import ACTIVATIONS, FIBRE_NORMS
from myotendon import equilibrium, fiber_velocity, simulate
from myotendon.params import MuscleParams, MuscleSet
from myotendon.errors import EquilibriumError, ParameterError
from myotendon.simulate import check_memory, n_steps_for
from myotendon.trajectory import FIELDS

METHODS = ("euler", "rk4", "implicit", "reference")
SPEEDS = (-1.0, -0.5, 0.0, 0.5, 1.0)
"""MTU speeds of the sweep, in v_max l_opt (lengthening positive)."""
SWEEP_DURATION = 0.1
_BEYOND_REAL_TENDONS = pytest.mark.filterwarnings("ignore::myotendon.errors.PhysicalRangeWarning")
"""The sweep's fastest lengthening ramps stretch tendons past 3 eps_ref on purpose (it tests the
numerics there, not physiology); the warning that says so is tested on its own below."""


# --- the robustness sweep (issue #2) -----------------------------------------------------------


@pytest.fixture(scope="module")
def sweep(gh2010, l_mtu_for):
    """Seven muscles x activations x fibre lengths x MTU speeds as one set of 1400 columns."""
    cols, l0, speed, act = [], [], [], []
    for m in gh2010:
        for a in ACTIVATIONS:
            for x in FIBRE_NORMS:
                start = l_mtu_for(m, x, a)
                for s in SPEEDS:
                    cols.append(m.replace(name=f"{m.name}_{len(cols)}"))
                    l0.append(start)
                    speed.append(s * m.v_max * m.l_opt)
                    act.append(a)
    return MuscleSet(cols), np.array(l0), np.array(speed), np.array(act)


def _ramp(l0, speed, dt):
    n_steps = round(SWEEP_DURATION / dt)
    t = np.arange(n_steps + 1) * dt
    return l0 + speed * t[:, None]


def _assert_sane(tr, ms):
    for field in tr.fields:
        assert np.all(np.isfinite(tr.data[field])), field
    assert np.all(tr.f_se >= 0.0)
    assert np.all(tr.l_ce > 0.0)
    assert np.all((tr.a >= 0.0) & (tr.a <= 1.0))


@_BEYOND_REAL_TENDONS
@pytest.mark.parametrize("dt", [1e-3, 1e-2], ids=["1ms", "10ms"])
def test_sweep_implicit_is_finite_and_physical(sweep, dt):
    ms, l0, speed, act = sweep
    table = _ramp(l0, speed, dt)
    assert table.min() > 0.0   # the ramps keep every MTU length positive
    tr = simulate(ms, SWEEP_DURATION, dt, table, act, a0=act)
    _assert_sane(tr, ms)
    # every step's Newton solve converged: the balance of docs/model.md §1 holds at the new state,
    # except where the fibre shortens at v_max (f_V = 0, the closed a -> 0 case of docs/model.md §5)
    balance = np.abs(tr.f_se - (tr.f_ce + tr.f_pe - tr.f_be)) / ms.f_max
    v_norm = tr.v_ce / (ms.v_max * ms.l_opt)
    regular = v_norm > -1.0 + 1e-9
    assert np.max(balance[regular]) <= 1e-5
    # where it does shorten at v_max, the tendon is slack (no force to balance)
    assert np.all(tr.f_se[~regular] <= 1e-5 * np.broadcast_to(ms.f_max, tr.f_se.shape)[~regular])


@_BEYOND_REAL_TENDONS
def test_sweep_ramp_as_callable_is_the_ramp_as_array(sweep):
    ms, l0, speed, act = sweep
    dt = 1e-2
    table = simulate(ms, SWEEP_DURATION, dt, _ramp(l0, speed, dt), act, a0=act, record=["l_ce", "f_se"])
    func = simulate(ms, SWEEP_DURATION, dt, lambda t: l0 + speed * t, act, a0=act, record=["l_ce", "f_se"])
    np.testing.assert_array_equal(table.l_ce, func.l_ce)
    np.testing.assert_array_equal(table.f_se, func.f_se)


@_BEYOND_REAL_TENDONS
@pytest.mark.parametrize("dt", [1e-3, 1e-2], ids=["1ms", "10ms"])
def test_sweep_geyer2003_is_finite_and_physical(sweep, dt):
    ms, l0, speed, act = sweep
    # l_mtu built for gh2010 keeps the tendon at or beyond slack: geyer2003's equilibrium exists
    tr = simulate(ms, SWEEP_DURATION, dt, _ramp(l0, speed, dt), act, a0=act, formulation="geyer2003")
    _assert_sane(tr, ms)
    v_norm = tr.v_ce / (ms.v_max * ms.l_opt)
    inside = np.abs(v_norm) < 1.0 - 1e-9   # outside, geyer2003 clamps its velocity by design
    balance = np.abs(tr.f_se - tr.f_ce - tr.f_pe) / ms.f_max
    assert np.max(balance[inside]) <= 1e-5


@_BEYOND_REAL_TENDONS
@pytest.mark.parametrize("dt", [1e-3, 1e-2], ids=["1ms", "10ms"])
def test_sweep_zero_activation_is_the_small_activation_limit(sweep, dt):
    ms, l0, speed, _ = sweep
    table = _ramp(l0, speed, dt)
    runs = {a: simulate(ms, SWEEP_DURATION, dt, table, a, a0=a, record=["l_ce", "f_se"])
            for a in (0.0, 1e-6, 1e-8)}
    d_l = {a: np.max(np.abs(runs[a].l_ce - runs[0.0].l_ce) / ms.l_opt) for a in (1e-6, 1e-8)}
    d_f = {a: np.max(np.abs(runs[a].f_se - runs[0.0].f_se) / ms.f_max) for a in (1e-6, 1e-8)}
    # the limit is approached like sqrt(a) (tendon strain and buffer compression go as sqrt(a f))
    assert d_l[1e-6] <= 2e-3 and d_f[1e-6] <= 1e-5
    assert d_l[1e-8] <= d_l[1e-6] / 5.0
    assert d_f[1e-8] <= d_f[1e-6] / 5.0


_DOMAIN = dict(
    f_max=st.floats(1.0, 1e4), l_opt=st.floats(0.01, 0.3), l_slack=st.floats(0.01, 0.5),
    v_max=st.floats(1.0, 20.0), w=st.floats(0.2, 0.9), c=st.floats(-8.0, -0.5),
    n=st.floats(1.05, 2.5), k=st.floats(0.5, 10.0), eps_ref=st.floats(0.01, 0.1),
    eps_pe=st.floats(0.2, 1.0), eps_be=st.floats(0.1, 0.6), tau=st.floats(0.005, 0.05),
    tau_deact=st.floats(0.005, 0.08),
)


@_BEYOND_REAL_TENDONS
@settings(max_examples=40, deadline=None)
@given(params=st.fixed_dictionaries(_DOMAIN),
       x0=st.floats(0.3, 1.8), strain0=st.floats(-0.05, 0.08), speed=st.floats(-1.0, 1.0),
       u0=st.floats(0.0, 1.0), u1=st.floats(0.0, 1.0), a0=st.floats(0.0, 1.0),
       dt=st.sampled_from([1e-3, 5e-3, 1e-2]))
def test_random_muscles_never_give_nan(params, x0, strain0, speed, u0, u1, a0, dt):
    m = MuscleParams("M", **params)
    duration = 0.05
    l_start = x0 * m.l_opt + m.l_slack * (1.0 + strain0)
    v = speed * m.v_max * m.l_opt
    # keep l_mtu positive over the run
    v = max(v, -0.9 * l_start / duration)
    try:
        tr = simulate(m, duration, dt, lambda t: l_start + v * t,
                      lambda t: u0 if t < duration / 2 else u1, a0=a0)
    except EquilibriumError as e:
        # a start shorter than the balanced fibre is refused with a reason, never a NaN
        assert "longer than the whole muscle-tendon unit" in str(e)
        return
    for field in tr.fields:
        assert np.all(np.isfinite(tr.data[field])), field
    assert np.all(tr.f_se >= 0.0) and np.all(tr.l_ce > 0.0)


# --- input forms -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def trio(gh2010):
    return gh2010.select(["VAS", "SOL", "GLU"])


@pytest.mark.parametrize("method", METHODS)
def test_scalar_vector_table_and_callable_give_the_same_result(trio, method):
    dt, n_steps = 1e-3, 40
    l_val, u_val = 0.33, 0.7
    forms_l = [l_val, np.full(3, l_val), np.full((n_steps + 1, 3), l_val), lambda t: l_val,
               lambda t: np.full(3, l_val)]
    forms_u = [u_val, np.full(3, u_val), np.full((n_steps + 1, 3), u_val), lambda t: u_val]
    base = simulate(trio, n_steps * dt, dt, l_val, u_val, method=method, a0=0.01)
    for lf in forms_l:
        for uf in forms_u:
            tr = simulate(trio, n_steps * dt, dt, lf, uf, method=method, a0=0.01)
            for field in FIELDS:
                np.testing.assert_array_equal(tr.data[field], base.data[field], err_msg=field)


@pytest.mark.parametrize("method", METHODS)
def test_per_muscle_and_time_varying_signals_agree_across_forms(trio, method):
    dt, n_steps = 1e-3, 60
    t = np.arange(n_steps + 1) * dt
    l0 = trio.l_opt + trio.l_slack * 1.01
    speed = np.array([0.3, -0.2, 0.1])
    l_table = l0 + speed * t[:, None]
    u_table = np.where(t[:, None] >= 0.02, np.array([1.0, 0.5, 0.2]), 0.01)
    by_table = simulate(trio, n_steps * dt, dt, l_table, u_table, method=method)
    by_func = simulate(trio, n_steps * dt, dt, lambda s: l0 + speed * s,
                       lambda s: u_table[round(s / dt)], method=method)
    for field in FIELDS:
        if method == "reference":
            # Radau also evaluates l_mtu between the samples, where the interpolated table and
            # the callable differ by rounding; its adaptive steps then differ too
            scale = {"f_ce": trio.f_max, "f_pe": trio.f_max, "f_be": trio.f_max, "f_se": trio.f_max,
                     "v_ce": trio.v_max * trio.l_opt}.get(field, 1.0)
            np.testing.assert_allclose(by_table.data[field] / scale, by_func.data[field] / scale,
                                       rtol=0, atol=1e-7, err_msg=field)
        else:
            np.testing.assert_array_equal(by_table.data[field], by_func.data[field], err_msg=field)
    # held per-muscle values: (n,) is the table of repeated rows
    held = simulate(trio, n_steps * dt, dt, l0, np.array([1.0, 0.5, 0.2]), method=method)
    held_table = simulate(trio, n_steps * dt, dt, np.tile(l0, (n_steps + 1, 1)),
                          np.tile([1.0, 0.5, 0.2], (n_steps + 1, 1)), method=method)
    for field in FIELDS:
        np.testing.assert_array_equal(held.data[field], held_table.data[field], err_msg=field)


@pytest.mark.parametrize("method", ["euler", "rk4", "implicit"])
def test_fixed_step_methods_see_l_mtu_only_at_the_samples(vas, method):
    # l_mtu is linear between its samples: two callables that agree at the step times but not
    # between them give the same run
    dt, n_steps = 1e-3, 50
    base = lambda t: 0.31 + 0.2 * t                                         # noqa: E731
    wiggly = lambda t: base(t) + 0.01 * math.sin(math.pi * round(t / dt, 9) + math.pi / 2) ** 2 \
        * (abs(t / dt - round(t / dt)) > 1e-9)                              # noqa: E731
    a = simulate(vas, n_steps * dt, dt, base, 1.0, method=method)
    b = simulate(vas, n_steps * dt, dt, wiggly, 1.0, method=method)
    np.testing.assert_array_equal(a.l_ce, b.l_ce)


def test_reference_interpolates_l_mtu_linearly_between_samples(vas):
    # a triangle wave sampled at the step times, against the same broken line given exactly
    dt, n_steps = 1e-3, 100
    t = np.arange(n_steps + 1) * dt
    knots_t = np.array([0.0, 0.03, 0.05, 0.08, 0.1])
    knots_l = np.array([0.31, 0.29, 0.33, 0.30, 0.31])
    table = np.interp(t, knots_t, knots_l)[:, None]
    by_table = simulate(vas, n_steps * dt, dt, table, 1.0, method="reference", record=["l_mtu", "l_ce", "f_se"])
    exact = simulate(vas, n_steps * dt, dt, lambda s: np.interp(s, knots_t, knots_l), 1.0,
                     method="reference", record=["l_mtu", "l_ce", "f_se"])
    # equal to the solver's tolerance (rounding moves its adaptive steps); holding l_mtu over
    # each step instead would be off by ~1e-4 m
    np.testing.assert_allclose(by_table.l_ce, exact.l_ce, rtol=0, atol=1e-10)
    np.testing.assert_allclose(by_table.f_se / vas.f_max, exact.f_se / vas.f_max, rtol=0, atol=1e-7)
    # the recorded l_mtu is the sample at each step time
    np.testing.assert_array_equal(by_table.l_mtu, table)


def test_u_is_clamped_to_the_unit_interval(trio):
    dt, n_steps = 1e-3, 30
    u_raw = np.array([1.7, -0.4, 0.5])
    raw = simulate(trio, n_steps * dt, dt, 0.3, u_raw)
    clipped = simulate(trio, n_steps * dt, dt, 0.3, np.clip(u_raw, 0, 1))
    for field in FIELDS:
        np.testing.assert_array_equal(raw.data[field], clipped.data[field], err_msg=field)
    np.testing.assert_array_equal(raw.u[0], [1.0, 0.0, 0.5])
    # the default initial activation is the clamped u(0)
    np.testing.assert_array_equal(raw.a[0], [1.0, 0.0, 0.5])
    # tables and callables are clamped too
    table = np.tile(u_raw, (n_steps + 1, 1))
    for u in (table, lambda t: u_raw):
        tr = simulate(trio, n_steps * dt, dt, 0.3, u)
        np.testing.assert_array_equal(tr.a, clipped.a)
        assert tr.u.min() == 0.0 and tr.u.max() == 1.0


BAD_SIMULATE = [
    (dict(u=math.nan), r"u must be finite \(it is clamped to \[0, 1\]\), got nan"),
    (dict(u=np.array([0.5, math.inf, 0.5])), r"u must be finite.*got inf"),
    (dict(u=lambda t: math.nan), r"u\(t=.*\) must be finite"),
    (dict(l_mtu=-0.3), r"l_mtu must be finite and > 0 \[m\], got -0\.3"),
    (dict(l_mtu=0.0), r"l_mtu must be finite and > 0 \[m\], got 0\.0"),
    (dict(l_mtu=math.nan), r"l_mtu must be finite and > 0 \[m\], got nan"),
    (dict(l_mtu=lambda t: 0.3 - 100.0 * t), r"l_mtu\(t=.*\) must be finite and > 0 \[m\]"),
    (dict(l_mtu=np.full(2, 0.3)), r"l_mtu must have shape \(3,\) or \(11, 3\), got \(2,\)"),
    (dict(u=np.ones((10, 3))), r"u must be a scalar or have shape \(3,\) or \(11, 3\).*got shape \(10, 3\)"),
    (dict(u=np.ones((11, 2))), r"u must be a scalar or have shape \(3,\) or \(11, 3\).*got shape \(11, 2\)"),
    (dict(u=np.ones((11, 3, 1))), r"u must be a scalar or have shape \(3,\) or \(11, 3\).*got shape \(11, 3, 1\)"),
    (dict(u=lambda t: np.ones(2)), r"u\(t=0\.0\) must give a number or shape \(3,\)"),
    (dict(u="full"), r"u must be a number, an array or a callable"),
    (dict(dt=0.0), r"dt must be finite and > 0 \[s\], got 0\.0"),
    (dict(dt=-1e-3), r"dt must be finite and > 0 \[s\], got -0\.001"),
    (dict(dt=math.inf), r"dt must be finite and > 0 \[s\], got inf"),
    (dict(duration=0.0), r"duration must be finite and > 0 \[s\], got 0\.0"),
    (dict(duration=-1.0), r"duration must be finite and > 0 \[s\], got -1\.0"),
    (dict(duration=math.nan), r"duration must be finite and > 0 \[s\], got nan"),
    (dict(method="Euler"), r"method must be one of \['bdf2', 'euler', 'implicit', 'reference', 'rk4'\], got 'Euler'"),
    (dict(formulation="hill"), r"formulation must be one of \['geyer2003', 'gh2010'\], got 'hill'"),
    (dict(every=0), r"every must be an integer >= 1, got 0"),
    (dict(every=-2), r"every must be an integer >= 1, got -2"),
    (dict(every=2.5), r"every must be an integer >= 1, got 2\.5"),
    (dict(every=True), r"every must be an integer >= 1, got True"),
    (dict(record=["f_se", "force"]), r"record must be a non-empty list of fields from \[.*\], got \['f_se', 'force'\]"),
    (dict(record=[]), r"record must be a non-empty list of fields"),
    (dict(a0=1.5), r"a0 must be in \[0, 1\], got 1\.5"),
    (dict(a0=np.ones(2)), r"a0 must be a scalar or have shape \(3,\)"),
    (dict(l_ce0=-0.01), r"l_ce0 must be in \(0, inf\], got -0\.01"),
]


@pytest.mark.parametrize(("change", "message"), BAD_SIMULATE,
                         ids=[f"{i}-{next(iter(c))}" for i, (c, _) in enumerate(BAD_SIMULATE)])
def test_bad_inputs_are_rejected_with_what_is_wrong(trio, change, message):
    args = {**dict(duration=0.01, dt=1e-3, l_mtu=0.3, u=0.5), **change}
    with pytest.raises(ValueError, match=message):
        simulate(trio, **args)


# --- outputs -----------------------------------------------------------------------------------


def test_record_keeps_only_the_fields_asked_for(trio):
    tr = simulate(trio, 0.02, 1e-3, 0.3, 0.5, record=["f_se", "a"])
    assert tr.fields == ("a", "f_se")
    assert set(tr.data) == {"a", "f_se"}
    with pytest.raises(AttributeError, match=r"field 'l_ce' was not recorded; recorded: \['a', 'f_se'\]"):
        tr.l_ce  # noqa: B018
    full = simulate(trio, 0.02, 1e-3, 0.3, 0.5)
    np.testing.assert_array_equal(tr.f_se, full.f_se)
    np.testing.assert_array_equal(tr.a, full.a)
    assert simulate(trio, 0.02, 1e-3, 0.3, 0.5, record="l_ce").fields == ("l_ce",)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("every", [1, 3, 7, 40])
def test_every_keeps_every_kth_step_with_the_full_runs_values(trio, method, every):
    dt, n_steps = 1e-3, 40
    u = np.where(np.arange(n_steps + 1) >= 5, 1.0, 0.01)[:, None] * np.ones(3)
    full = simulate(trio, n_steps * dt, dt, 0.3, u, method=method)
    part = simulate(trio, n_steps * dt, dt, 0.3, u, method=method, every=every)
    # every k-th step, and the last one always (40 is not a multiple of 3, 7)
    rows = sorted(set(range(0, n_steps + 1, every)) | {n_steps})
    np.testing.assert_array_equal(part.t, full.t[rows])
    assert part.t[-1] == full.t[-1]
    for field in FIELDS:
        np.testing.assert_array_equal(part.data[field], full.data[field][rows], err_msg=field)
    assert part.meta["every"] == every


def test_every_across_compiled_chunks_keeps_the_full_runs_values(gh2010):
    # 3000 muscles x 1000 steps is more than one chunk of the time loop (2**21 muscle-steps)
    cols = [m.replace(name=f"{m.name}{j}") for j in range(429) for m in gh2010][:3000]
    ms = MuscleSet(cols)
    l_mtu = ms.l_opt + ms.l_slack * 1.01
    u = lambda t: np.full(len(ms), 1.0 if t >= 0.2 else 0.01)              # noqa: E731
    dt, n_steps = 1e-3, 1000
    full = simulate(ms, n_steps * dt, dt, l_mtu, u, record=["f_se"])
    part = simulate(ms, n_steps * dt, dt, l_mtu, u, record=["f_se"], every=7)
    np.testing.assert_array_equal(part.f_se, full.f_se[sorted(set(range(0, n_steps + 1, 7)) | {n_steps})])
    small = simulate(gh2010, n_steps * dt, dt, l_mtu[:7], lambda t: u(t)[:7], record=["f_se"])
    np.testing.assert_array_equal(full.f_se[:, 7:14], small.f_se)


def test_ten_thousand_muscles(gh2010, rng):
    cols = [m.replace(name=f"{m.name}{j}") for j in range(1429) for m in gh2010][:10_000]
    ms = MuscleSet(cols)
    x = rng.uniform(0.5, 1.5, len(ms))
    l_mtu = x * ms.l_opt + ms.l_slack * 1.01
    u = rng.uniform(0.0, 1.0, len(ms))
    dt, duration = 1e-3, 0.5
    tr = simulate(ms, duration, dt, l_mtu, u, record=["f_se"], every=100)
    assert tr.fields == ("f_se",)
    assert tr.f_se.shape == (6, 10_000)
    np.testing.assert_allclose(tr.t, [0.0, 0.1, 0.2, 0.3, 0.4, 0.5], rtol=0, atol=1e-12)
    assert np.all(np.isfinite(tr.f_se)) and np.all(tr.f_se >= 0)
    # each muscle moves on its own: a few columns re-run alone are bitwise the same
    for j in (0, 4321, 9999):
        alone = simulate(ms[j], duration, dt, l_mtu[j], u[j], record=["f_se"], every=100)
        np.testing.assert_array_equal(tr.f_se[:, j], alone.f_se[:, 0])


@pytest.mark.parametrize("method", METHODS)
def test_results_are_bitwise_deterministic(trio, method):
    dt, n_steps = 1e-3, 50
    u = lambda t: np.array([1.0, 0.3, 0.01]) if t >= 0.01 else np.full(3, 0.01)  # noqa: E731
    one = simulate(trio, n_steps * dt, dt, lambda t: 0.3 + 0.1 * t, u, method=method)
    two = simulate(trio, n_steps * dt, dt, lambda t: 0.3 + 0.1 * t, u, method=method)
    np.testing.assert_array_equal(one.t, two.t)
    for field in FIELDS:
        np.testing.assert_array_equal(one.data[field], two.data[field], err_msg=field)


@pytest.mark.parametrize("method", ["euler", "rk4", "implicit"])
def test_runs_start_exactly_at_static_equilibrium(gh2010, method):
    l_mtu = gh2010.l_opt + gh2010.l_slack
    tr = simulate(gh2010, 0.05, 1e-3, l_mtu, 1.0, method=method, a0=0.01)
    np.testing.assert_array_equal(tr.a[0], 0.01)
    np.testing.assert_array_equal(tr.l_ce[0], equilibrium(gh2010, l_mtu, 0.01))
    # the explicit methods take v_ce from the state (docs/model.md §4): at equilibrium it is ~0
    v_state = fiber_velocity(gh2010, l_mtu, tr.l_ce[0], 0.01)
    assert np.max(np.abs(v_state / (gh2010.v_max * gh2010.l_opt))) < 1e-9
    if method == "implicit":
        np.testing.assert_array_equal(tr.v_ce[0], 0.0)
    else:
        np.testing.assert_array_equal(tr.v_ce[0], v_state)
    np.testing.assert_array_equal(tr.l_mtu[0], l_mtu)
    # a static state held stays exactly static under the implicit method (docs/model.md §4)
    if method == "implicit":
        held = simulate(gh2010, 0.05, 1e-3, l_mtu, 0.3, method=method)
        np.testing.assert_array_equal(held.v_ce, 0.0)
        np.testing.assert_array_equal(held.l_ce, np.broadcast_to(held.l_ce[0], held.l_ce.shape))


def test_given_initial_fibre_length_is_used(vas):
    from myotendon.mtu import fiber_velocity

    tr = simulate(vas, 0.01, 1e-3, 0.31, 0.5, l_ce0=0.07, a0=0.5)
    assert tr.l_ce[0, 0] == 0.07
    # its initial velocity is the explicit one of that state...
    assert tr.v_ce[0, 0] == float(fiber_velocity(vas, 0.31, 0.07, 0.5)[0])
    # ...e.g. with the tendon at its slack length, shortening at v_max
    slack = simulate(vas, 0.01, 1e-3, 0.31, 0.5, l_ce0=0.08, a0=0.5)
    assert slack.v_ce[0, 0] == pytest.approx(-12.0 * 0.08, rel=1e-12)


def test_step_count_times_and_meta(vas):
    tr = simulate(vas, 0.0105, 1e-3, 0.31, 0.5)
    assert n_steps_for(0.0105, 1e-3) == 11 and len(tr.t) == 12
    np.testing.assert_array_equal(tr.t, np.arange(12) * 1e-3)
    assert tr.meta["n_steps"] == 11 and tr.meta["duration"] == pytest.approx(0.011)
    assert tr.meta["method"] == "implicit" and tr.meta["formulation"] == "gh2010" and tr.meta["dt"] == 1e-3
    # duration an exact multiple of dt up to rounding: no extra step
    assert n_steps_for(0.3, 0.1) == 3 and n_steps_for(0.5, 1e-4) == 5000
    # long runs: the tolerance never takes whole steps off, and a fraction of a step still counts
    assert n_steps_for(3600.0, 1e-9) == 3_600_000_000_000
    assert n_steps_for(3600.0 + 0.5e-9, 1e-9) == 3_600_000_000_001
    assert n_steps_for(1e4 * 0.1, 0.1) == 10_000 and n_steps_for(1000.05, 0.1) == 10_001


def test_forces_in_the_result_are_those_of_its_states(trio):
    tr = simulate(trio, 0.05, 1e-3, lambda t: 0.3 + 0.2 * t, lambda t: 1.0 if t > 0.01 else 0.01)
    from myotendon.mtu import mtu_forces

    for k in (0, 17, 50):
        f = mtu_forces(trio, tr.l_mtu[k], tr.l_ce[k], tr.v_ce[k], tr.a[k])
        for name in ("f_ce", "f_pe", "f_be", "f_se"):
            np.testing.assert_array_equal(tr.data[name][k], f[name])
    # the implicit method's v_ce is its backward difference
    np.testing.assert_allclose(tr.v_ce[1:], np.diff(tr.l_ce, axis=0) / 1e-3, rtol=1e-9, atol=1e-12)


def test_progress_bar_does_not_change_the_result(vas, capsys):
    quiet = simulate(vas, 0.02, 1e-3, 0.31, 1.0)
    loud = simulate(vas, 0.02, 1e-3, 0.31, 1.0, progress=True)
    np.testing.assert_array_equal(quiet.f_se, loud.f_se)
    assert "simulating" in capsys.readouterr().err  # the bar is shown, on stderr


@pytest.mark.parametrize("method", ["euler", "rk4"])
def test_explicit_methods_warn_below_their_safe_activation(method):
    m = MuscleParams("VAS", 6000.0, 0.08, 0.23, 12.0)
    with pytest.warns(RuntimeWarning, match="use method='implicit'"):
        simulate(m, 0.01, 1e-4, 0.31, 1e-7, method=method, a0=0.5)
    with pytest.warns(RuntimeWarning, match="activation or excitation 0.0"):
        simulate(m, 0.01, 1e-4, 0.31, 0.5, method=method, a0=0.0)


def test_implicit_method_does_not_warn_at_zero_activation(recwarn):
    m = MuscleParams("VAS", 6000.0, 0.08, 0.23, 12.0)
    simulate(m, 0.01, 1e-3, 0.31, 0.0, a0=0.0)
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]


@pytest.mark.parametrize("formulation", ["gh2010", "geyer2003"])
def test_zero_activation_is_the_limit_with_a_slack_tendon_in_both_formulations(vas, formulation):
    """Regression (review 1.1): a flat residual at tiny a must not stop Newton early."""
    l_mtu = float(vas.l_slack[0] + 0.7 * vas.l_opt[0])
    runs = {a: simulate(vas, 0.05, 1e-3, l_mtu, a, a0=a, l_ce0=0.9 * vas.l_opt[0],
                        formulation=formulation).l_ce[:, 0] / vas.l_opt[0]
            for a in (0.0, 1e-12, 1e-10, 1e-8)}
    assert abs(runs[0.0][-1] - 0.7) < 1e-9  # shortened at v_max until just taut
    gaps = [np.max(np.abs(runs[a] - runs[0.0])) for a in (1e-8, 1e-10, 1e-12)]
    # lead's measurement: 9.1e-6, 9.1e-7, 9.1e-8 l_opt (the gap closes like sqrt(a))
    assert gaps[0] < 2e-5 and gaps[1] < 0.2 * gaps[0] and gaps[2] < 0.2 * gaps[1]


@pytest.mark.parametrize("method", ["euler", "rk4"])
def test_explicit_methods_keep_activation_in_its_domain_at_large_steps(vas, method):
    tr = simulate(vas, 0.2, 0.025, float(vas.l_opt[0] + vas.l_slack[0]),
                  lambda t: 1.0 if t < 0.1 else 0.01, method=method, a0=0.01)
    assert np.all((tr.a >= 0.0) & (tr.a <= 1.0)) and np.all(np.isfinite(tr.f_se))


def test_a_callable_input_is_evaluated_once_per_step_time(vas):
    calls = []

    def u(t):
        calls.append(t)
        return 0.5

    simulate(vas, 0.01, 1e-3, 0.31, u)
    # the step times 0..10 ms once each, plus the start (read before the run)
    assert len(calls) == 12 and sorted(set(np.round(calls, 12))) == list(np.round(np.arange(11) * 1e-3, 12))


# --- memory: estimated before allocating (issue #9) ----------------------------------------------


@pytest.mark.parametrize(("duration", "dt", "size"), [(1e4, 1e-4, "8.2 GiB"), (3600.0, 1e-9, "288 TiB")])
def test_a_run_too_large_for_memory_is_refused_before_allocating(vas, duration, dt, size):
    # the examples: records of 1e8 steps (7 GB asked for without a word) and of 3.6e12
    # (a raw allocation error); refused at once, with the size and what shrinks it
    with pytest.raises(ParameterError, match=rf"^the run would need {re.escape(size)} of memory \(.* recorded steps "
                                             r"x 1 muscle\(s\) x 9 field\(s\) x 8 bytes, plus times\), more than "
                                             r"MEMORY_MAX = 2 GiB: record every k-th step only \(every >= \d+\), "
                                             r"fewer fields \(record=\[\.\.\.\], 9 now\), or take fewer steps"):
        simulate(vas, duration, dt, 0.31, 1.0)


def test_memory_estimate_follows_record_and_every(vas, monkeypatch):
    import importlib

    sim_module = importlib.import_module("myotendon.simulate")

    # the same run fits once the records are small enough
    assert check_memory(10**8, 1, 1, 100) == (10**6 + 1) * 8 * 3
    with pytest.raises(ParameterError, match=r"every >= 5\b"):
        check_memory(10**8, 1, 9, 1)
    # the estimate is what simulate checks: a small limit refuses a small run, and its advice works
    monkeypatch.setattr(sim_module, "MEMORY_MAX", 4000)
    with pytest.raises(ParameterError, match=r"\(every >= 3\)"):
        simulate(vas, 0.1, 1e-3, 0.31, 1.0)
    assert len(simulate(vas, 0.1, 1e-3, 0.31, 1.0, every=3).t) == 35      # 0, 3, ..., 99 and 100
    assert simulate(vas, 0.1, 1e-3, 0.31, 1.0, record=["f_se"], every=2).fields == ("f_se",)


def test_a_start_with_the_fibre_longer_than_the_unit_is_refused(gh2010):
    from myotendon.errors import EquilibriumError

    with pytest.raises(EquilibriumError, match="muscle 'SOL'.*longer than the whole muscle-tendon unit"):
        simulate(gh2010.select(["SOL"]), 0.01, 1e-3, 1e-3, 1.0)


# --- outputs far outside any muscle's range (issue #9) -------------------------------------------


def test_a_tendon_force_beyond_any_real_tendon_warns_naming_muscle_peak_and_length(trio, recwarn):
    from myotendon.errors import PhysicalRangeWarning

    # the example: VAS held at l_mtu = 1 m (l_opt + l_slack = 0.31 m) pulls 163 F_max
    vas = trio.select(["VAS"])
    with pytest.warns(PhysicalRangeWarning, match=r"^tendon force above 9 F_max \(a tendon strain above 3 eps_ref, "
                                                  r"beyond any real tendon\): muscle 'VAS' 163 F_max at t=0 s \(l_mtu = 1 m, "
                                                  r"l_opt \+ l_slack = 0.31 m\)") as record:
        simulate(vas, 0.01, 1e-3, 1.0, 1.0)
    assert len(record) == 1 and record[0].filename == __file__
    # from the lengths when the force is not recorded, for every method
    for method in ("implicit", "reference"):
        with pytest.warns(PhysicalRangeWarning, match="muscle 'VAS' 163 F_max"):
            simulate(vas, 0.01, 1e-3, 1.0, 1.0, record=["l_mtu", "l_ce"], method=method)
    # one warning for all the muscles concerned; the ordinary run says nothing
    with pytest.warns(PhysicalRangeWarning, match=r"muscle 'VAS' .* F_max.*; muscle 'GLU' .* F_max"):
        simulate(trio, 0.01, 1e-3, [1.0, 0.3, 1.0], 1.0)
    with pytest.warns(PhysicalRangeWarning, match=r"; muscle 'GAS' .*; and 4 more muscle\(s\); is l_mtu in") as record:
        simulate(trio_all := gh2010_all(), 0.01, 1e-3, 1.0, 1.0)   # seven muscles: three named, one line
    assert len(record) == 1 and len(trio_all) == 7
    recwarn.clear()
    simulate(trio, 0.05, 1e-3, trio.l_opt + trio.l_slack * 1.1, 1.0)
    assert not recwarn.list


def gh2010_all():
    from myotendon.presets import geyer_herr_2010

    return geyer_herr_2010()


def test_a_non_finite_force_is_an_error_naming_muscle_field_time_and_value():
    import warnings

    from myotendon.errors import PhysicalRangeWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PhysicalRangeWarning)
        huge = MuscleParams("HUGE", 1e308, 0.08, 0.23, 12.0)   # legal: (0, inf)
        with pytest.raises(FloatingPointError, match=r"^muscle 'HUGE': f_pe is inf N at t=0.0 s; forces must be finite"):
            simulate(huge, 0.01, 1e-3, 0.5, 1.0)
