"""The error-controlled coupled method (method="ars443") against the tight SciPy reference of the
continuous coupled system: order, error control, events, zero activation, scope."""

from __future__ import annotations

import numpy as np
import pytest

import myotendon.mujoco as mm
from myotendon.errors import ParameterError
from myotendon.mujoco.stages import NoForces
from myotendon.mujoco.coupled import (
    coupled_reference,
    piecewise_excitation,
    simulate_coupled,
)


@pytest.fixture(scope="module")
def mass():
    return mm.load_builtin("hanging_mass")


@pytest.fixture(scope="module")
def arm():
    return mm.load_builtin("planar_arm")


def square(t: float) -> float:
    return 0.8 if (t % 0.5) < 0.25 else 0.05


def test_third_order_on_a_smooth_scene(mass):
    # excitation 0.8 from equilibrium at a = 0.3: the fibre shortens throughout (v_ce < 0, away
    # from f_V's kink at v = 0), so the solution is smooth; fixed steps, no error control
    T = 0.1
    ref = coupled_reference(mass, T, 0.8, a0=0.3, t_eval=[T])
    errs = []
    for n_steps in (20, 40, 80, 160):
        res = simulate_coupled(mass, T, 0.8, a0=0.3, h_fixed=T / n_steps, t_eval=[T])
        assert res.counters["steps"] == n_steps
        assert np.all(res.muscles.v_ce[1:] < 0)
        errs.append(abs(res.qpos[-1, 0] - ref.qpos[-1, 0]))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 2.8), orders


@pytest.mark.parametrize("method", ["ars443", "ark436", "ark548"])
@pytest.mark.parametrize("excitation", [0.3, square], ids=["constant", "square"])
def test_error_follows_the_tolerance(mass, excitation, method):
    grid = np.arange(0, 51) * 0.01
    ref = coupled_reference(mass, 0.5, excitation, t_eval=grid)
    errs, steps = [], []
    for rtol in (1e-4, 1e-6, 1e-8):
        res = mass.simulate(0.5, excitation, method=method, rtol=rtol, atol=rtol / 100,
                            t_eval=grid)
        assert res.success and res.counters["failed"] == 0
        np.testing.assert_allclose(res.t, grid, rtol=0, atol=1e-12)
        errs.append(np.max(np.abs(res.qpos[:, 0] - ref.qpos[:, 0])))
        steps.append(res.counters["steps"])
    # tighter tolerances: smaller errors, more steps; the error stays within the tolerance's
    # reach (the slider moves ~1-2 cm, so rtol x that scale, with a margin for accumulation)
    assert errs[0] > errs[1] > errs[2], errs
    assert steps[0] < steps[1] < steps[2]
    assert errs[2] < 1e-7 and errs[1] < 1e-5, errs


def test_fourth_order_on_a_smooth_scene(mass):
    # the scene of the third-order test, by "ark436" (every muscle active, so every step is an
    # ARK4(3)6L[2]SA step)
    T = 0.1
    ref = coupled_reference(mass, T, 0.8, a0=0.3, t_eval=[T])
    errs = []
    for n_steps in (20, 40, 80, 160):
        res = simulate_coupled(mass, T, 0.8, a0=0.3, h_fixed=T / n_steps, t_eval=[T],
                               method="ark436")
        assert res.counters["steps"] == n_steps
        assert res.counters["evaluations"] == 6 * n_steps
        errs.append(abs(res.qpos[-1, 0] - ref.qpos[-1, 0]))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 3.7), orders


@pytest.mark.parametrize("name", ["ark436", "ark548"])
def test_ark_tableaus_have_their_orders(name):
    # the coefficients as typed: each part and the coupling of order 4 (the conditions checked
    # here; ARK5(4)8L[2]SA's fifth-order bushy-tree ones too), the embedded weights one order
    # less, the first stage explicit in both parts, the implicit part stiffly accurate
    from myotendon.mujoco import adaptive as ad

    ae, ai, b, d, c, gamma = {
        "ark436": (ad.AE4, ad.AI4, ad.B4, ad.D4, ad.C4, ad.GAMMA4),
        "ark548": (ad.AE5, ad.AI5, ad.B5, ad.D5, ad.C5, ad.GAMMA5)}[name]
    ns = b.size
    np.testing.assert_allclose(ai.sum(axis=1), c, atol=1e-15)
    np.testing.assert_allclose(ae.sum(axis=1), c, atol=1e-15)
    np.testing.assert_array_equal(ai[ns - 1], b)
    assert np.all(np.triu(ae) == 0) and ai[0, 0] == 0 and np.all(np.diag(ai)[1:] == gamma)
    for a_ in (ae, ai):
        third = [d.sum() - 1, d @ c - 1 / 2, d @ c**2 - 1 / 3, d @ a_ @ c - 1 / 6]
        fourth = [b @ c**3 - 1 / 4, b @ (c * (a_ @ c)) - 1 / 8, b @ a_ @ c**2 - 1 / 12,
                  b @ a_ @ a_ @ c - 1 / 24]
        np.testing.assert_allclose(third, 0, atol=1e-15)
        np.testing.assert_allclose([b.sum() - 1, b @ c - 1 / 2, b @ c**2 - 1 / 3,
                                    b @ a_ @ c - 1 / 6, *fourth], 0, atol=1e-15)
        if name == "ark548":
            np.testing.assert_allclose([b @ c**4 - 1 / 5, b @ a_ @ c**3 - 1 / 20,
                                        b @ a_ @ a_ @ a_ @ c - 1 / 120], 0, atol=1e-15)
    coupling = [b @ ae @ ai @ c - 1 / 24, b @ ai @ ae @ c - 1 / 24, b @ (c * (ai @ c)) - 1 / 8]
    np.testing.assert_allclose(coupling, 0, atol=1e-15)


def test_fifth_order_pair_on_a_smooth_scene(mass):
    # ARK5(4)8L[2]SA on the smooth scene: the error falls by more than 2^4 per halving and is
    # far below the fourth-order pair's at the same steps
    T = 0.1
    ref = coupled_reference(mass, T, 0.8, a0=0.3, t_eval=[T])
    errs = {}
    for method in ("ark436", "ark548"):
        errs[method] = []
        for n_steps in (10, 20, 40, 80):
            res = simulate_coupled(mass, T, 0.8, a0=0.3, h_fixed=T / n_steps, t_eval=[T],
                                   method=method)
            errs[method].append(abs(res.qpos[-1, 0] - ref.qpos[-1, 0]))
        if method == "ark548":
            assert res.counters["evaluations"] == 8 * n_steps
    e5 = np.array(errs["ark548"])
    assert np.all(np.log2(e5[:-1] / e5[1:]) > 4.1), e5
    assert np.all(e5 < 0.1 * np.array(errs["ark436"]))


def test_steps_end_on_excitation_changes(mass):
    res = mass.simulate(1.0, square, method="ars443", rtol=1e-6, atol=1e-8)
    # every step is recorded: the switch times are step ends, and the excitation recorded
    # after a step is the one held over it
    for t_switch in (0.25, 0.5, 0.75):
        assert np.min(np.abs(res.t - t_switch)) < 1e-12
    held = np.array([square(t - 1e-9) for t in res.t[1:]])
    np.testing.assert_array_equal(res.muscles.u[1:, 0], held)


def test_piecewise_excitation_breaks_only_where_it_changes():
    table = np.repeat([[0.2], [0.2], [0.0], [1.5]], 3, axis=0)
    e = piecewise_excitation(table, 1, 0.012, 0.001)
    assert e.breaks.tolist() == pytest.approx([0.0, 0.006, 0.009], abs=1e-15)
    assert e.rows[:, 0].tolist() == [0.2, 0.0, 1.0]  # clamped to [0, 1]


@pytest.mark.parametrize("method", ["ars443", "ark436", "ark548"])
def test_through_zero_activation_the_arm_never_fails(arm, method):
    # random excitations held 0.1 s, 40 % of them exactly zero; muscles start at a = 0 where the
    # first row is zero: the fibre is at the singular point of the explicit relation, which the
    # method never evaluates
    rng = np.random.default_rng(0)
    rows = rng.uniform(0.0, 1.0, (60, arm.n_muscles))
    rows[rng.uniform(size=rows.shape) < 0.4] = 0.0
    rows[0, :3] = 0.0
    table = np.repeat(rows, 100, axis=0)
    res = arm.simulate(6.0, table, method=method, rtol=1e-5, atol=1e-7,
                       t_eval=np.arange(0, 601) * 0.01)
    assert res.success, res.message
    assert res.counters["failed"] == 0
    assert np.min(res.muscles.a) == 0.0 and np.all(np.isfinite(res.muscles.f_se))
    assert np.all(np.isfinite(res.qpos))


@pytest.mark.parametrize("method", ["ars443", "ark436"])
def test_a_fast_arm_at_its_shoulder_stop_keeps_its_paths_and_never_fails(arm, method):
    # this draw drives the shoulder into its upper stop at about 1 rad/s; with the range's end
    # at 1.6 rad the soft limit let it reach 1.6165 rad, past the posterior deltoid's path flip
    # (1.6095 rad), and on the way back the path jumped by 3 cm: a diverged run at 0.3634 s
    rng = np.random.default_rng(0)
    rows = rng.uniform(0.0, 1.0, (30, arm.n_muscles))
    rows[rng.uniform(size=rows.shape) < 0.4] = 0.0
    res = arm.simulate(1.0, np.repeat(rows, 100, axis=0), method=method, rtol=1e-6,
                       atol=1e-8, t_eval=np.arange(0, 101) * 0.01)
    assert res.success, res.message
    assert res.counters["failed"] == 0
    assert np.max(res.qpos[:, 0]) > arm.mj_model.jnt_range[0, 1]  # it does reach the stop


def test_fixed_step_default_is_unchanged(mass):
    a = mass.simulate(0.05, 0.3)
    b = mass.simulate(0.05, 0.3, method="implicit")
    np.testing.assert_array_equal(a.qpos, b.qpos)
    assert a.meta["method"] == "implicit"


def test_bad_arguments_are_named(mass):
    with pytest.raises(ParameterError, match="rtol"):
        mass.simulate(0.1, 0.3, rtol=1e-6)  # fixed-step method
    with pytest.raises(ValueError, match="rtol"):
        mass.simulate(0.1, 0.3, method="ars443", rtol=-1.0)
    with pytest.raises(ValueError, match="atol"):
        mass.simulate(0.1, 0.3, method="ars443", atol=[1e-8, 1e-8])
    with pytest.raises(ParameterError, match="forces"):
        mass.simulate(0.1, 0.3, method="ars443", forces=NoForces())


def test_newton_iterations_are_counted_and_few(mass):
    # the square wave's transients: each fibre stage's Newton solve starts from the last stage's
    # rate, so it converges in a few iterations (one balance evaluation each)
    res = mass.simulate(0.5, square, method="ars443", rtol=1e-7, atol=1e-9, t_eval=[0.5])
    stages = res.counters["evaluations"] * mass.n_muscles
    per_stage = res.counters["newton_iterations"] / stages
    assert 1.0 <= per_stage <= 3.5, per_stage


def test_error_scale_uses_the_largest_magnitude_so_far():
    # a component passing through zero (a joint velocity at a reversal) is measured against the
    # largest magnitude it has had, not against atol alone
    from myotendon.mujoco import adaptive as ad

    nv, n = 1, 1
    ke_q, ke_v = np.zeros((5, nv)), np.zeros((5, nv))
    ke_v[1] = 1.0  # an error in the velocity's stages only
    ki_a, ki_l = np.zeros((5, n)), np.zeros((5, n))
    zeros_v, zeros_m = np.zeros(nv), np.zeros(n)
    atol = np.full(4, 1e-9)

    def norm(v_max):
        y_max = np.zeros((4, 1))
        y_max[1, 0] = v_max
        return ad._error_norm(1e-3, zeros_v, zeros_v, zeros_m, zeros_m, ke_q, ke_v, ki_a,
                              ki_l, zeros_v, zeros_v, zeros_m, zeros_m, y_max, 1e-6, atol)

    w = ad.AE[4, 1] - ad.B_HAT_E[1]
    expected = abs(1e-3 * w) / (1e-9 + 1e-6 * 0.5) / 2.0  # RMS over 4 components
    assert norm(0.5) == pytest.approx(expected, rel=1e-12)
    assert norm(0.0) == pytest.approx(norm(0.5) * (1e-9 + 0.5e-6) / 1e-9, rel=1e-12)


def test_first_state_matches_the_checked_equilibrium(arm):
    # the compiled set-up (lengths, static equilibrium, first rates in one call) starts every
    # fibre where the validated Python equilibrium puts it
    from myotendon.mtu import equilibrium

    q0 = arm.mj_model.qpos0 + 0.3
    a0 = np.linspace(0.0, 1.0, arm.n_muscles)
    res = arm.simulate(0.01, 0.2, method="ars443", qpos0=q0, a0=a0, t_eval=[0.01])
    expected = equilibrium(arm.muscles, arm.lengths(q0), a0)
    np.testing.assert_array_equal(res.muscles.l_ce[0], expected)
    np.testing.assert_array_equal(res.muscles.l_mtu[0], arm.lengths(q0))


def test_no_equilibrium_at_the_start_is_named(mass):
    from myotendon.errors import EquilibriumError

    # a path shorter than the balanced fibre: the checked equilibrium names muscle and length
    with pytest.raises(EquilibriumError, match="lifter.*l_mtu"):
        mass.simulate(0.01, 0.3, method="ars443", qpos0=[0.44])


def test_mujoco_timer_is_back_after_a_run(mass):
    # the run switches MuJoCo's profiling timer off (it reads the clock at every stage) and
    # puts it back
    from myotendon.mujoco import _capi

    before = _capi._MJCB_TIME.value
    mass.simulate(0.05, square, method="ars443", rtol=1e-6, atol=1e-8)
    assert _capi._MJCB_TIME.value == before


@pytest.mark.parametrize("method", ["ark436", "ark548"])
def test_high_order_steps_end_where_a_fibre_turns(mass, method):
    # f_V's slope jumps at v_ce = 0: a step of the fourth- or fifth-order pair across a turn is
    # cut to end there, so every step over which the fibre rate changes sign starts at the turn
    from myotendon.mujoco import adaptive as ad

    res = mass.simulate(1.0, square, method=method, rtol=1e-8, atol=1e-10)
    assert res.success and res.counters["kink_cuts"] > 0
    v = res.muscles.v_ce[:, 0]
    # sign changes into a clear motion the other way (a fibre at rest cuts no step)
    turns = np.flatnonzero((v[1:] * v[:-1] <= 0) & (np.abs(v[1:]) > 100 * ad.KINK_V_EPS))
    assert turns.size >= 6, res.t[turns]  # the square wave turns the fibre 6-8 times a second
    start = np.abs(v[turns])
    assert np.all((start <= ad.KINK_V_EPS) | (start < 0.01 * np.abs(v[turns + 1]))), (
        res.t[turns], v[turns], v[turns + 1])


@pytest.mark.parametrize("method", ["ark436", "ark548"])
def test_square_wave_error_stays_within_the_tolerance(mass, method):
    # the square wave turns the fibre 8 times a second; without the cut steps there the
    # fifth-order pair ended 4.4e-7 m off at rtol = 1e-7, the fourth-order one 1.9e-7 m
    grid = np.arange(0, 101) * 0.01
    ref = coupled_reference(mass, 1.0, square, t_eval=grid)
    res = mass.simulate(1.0, square, method=method, rtol=1e-7, atol=1e-9, t_eval=grid)
    err = np.max(np.abs(res.qpos[:, 0] - ref.qpos[:, 0]))
    assert err < 1.5e-7, err


def test_fibre_error_filter_is_one_minus_gamma_h_times_the_fibre_eigenvalue(mass):
    # the filter of the fibre's error estimate, 1 - hg dv_ce/dl_ce, against a central
    # difference of the explicit force-velocity relation at a lengthening, weakly active state
    from myotendon.mtu import formulation_code, v_ce_explicit
    from myotendon.mujoco import adaptive as ad

    p = mass.muscles.packed
    form = formulation_code("gh2010")
    res = mass.simulate(0.35, square, method="ark548", rtol=1e-8, atol=1e-10, t_eval=[0.35])
    a, l_ce, l_mtu = res.muscles.a[-1, 0], res.muscles.l_ce[-1, 0], res.muscles.l_mtu[-1, 0]
    v = v_ce_explicit(p, 0, form, a, l_mtu, l_ce)
    assert v > 0.1 and a < 0.1  # a stiff phase: lengthening at low activation
    d = 1e-9
    lam = (v_ce_explicit(p, 0, form, a, l_mtu, l_ce + d)
           - v_ce_explicit(p, 0, form, a, l_mtu, l_ce - d)) / (2 * d)
    assert lam < -1e3
    for hg in (1e-5, 1e-4, 1e-3):
        assert ad._fibre_damping(p, 0, form, hg, a, l_ce, v, l_mtu) == pytest.approx(
            1.0 - hg * lam, rel=1e-5)


def test_a_fibre_coming_to_rest_does_not_stall_the_steps(arm):
    # random excitations (at least 0.05, so the high-order steps run); near t = 0.3 s a fibre
    # slows to rest, its rate touching zero without crossing: cutting every step there at the
    # "turn" took a million steps (two million cuts) here
    rng = np.random.default_rng(0)
    rows = rng.uniform(0.0, 1.0, (20, arm.n_muscles))
    rows[rng.uniform(size=rows.shape) < 0.4] = 0.0
    table = np.repeat(np.maximum(rows, 0.05), 100, axis=0)
    res = arm.simulate(0.6, table, method="ark548", rtol=1e-10, atol=1e-12, t_eval=[0.6])
    assert res.success
    assert res.counters["steps"] < 5000 and res.counters["kink_cuts"] < 100, res.counters
