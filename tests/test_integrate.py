"""Tests of ``myotendon.integrate``: accuracy, order and stability of the methods (docs/model.md §4, §5).

The issue's step-excitation test: VAS at l_mtu = l_opt + l_slack, u = 0.01, then 1 from 0.1 s
to 0.3 s, then 0.01 again, for 0.5 s, from the static equilibrium at a = 0.01. The error of a
run is max over time of |f_se - f_se_reference| / F_max, the reference being the ``"reference"``
method (SciPy Radau, tight tolerances) evaluated at the same step times.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from myotendon import simulate
from myotendon.activation import activation_decay
from myotendon.integrate import METHODS, advance, start_history
from myotendon.mtu import FORMULATIONS, equilibrium

DURATION = 0.5
T_ON, T_OFF = 0.1, 0.3
U_LOW, U_HIGH = 0.01, 1.0
DT_REF = 1e-4


def step_excitation(dt: float) -> np.ndarray:
    """``u`` at the step times, shape ``(n_steps + 1, 1)``, held over each step."""
    n_steps = round(DURATION / dt)
    k = np.arange(n_steps + 1)
    on = (k >= round(T_ON / dt)) & (k < round(T_OFF / dt))
    return np.where(on, U_HIGH, U_LOW)[:, None]


def run_step(vas, method: str, dt: float, **kw):
    l_mtu = float(vas.l_opt[0] + vas.l_slack[0])
    return simulate(vas, DURATION, dt, l_mtu, step_excitation(dt), method=method, a0=U_LOW, **kw)


@pytest.fixture(scope="module")
def reference(vas):
    """The reference run at 0.1 ms (about 1 s): computed once for the module."""
    return run_step(vas, "reference", DT_REF)


@pytest.fixture(scope="module")
def errors(vas, reference):
    """Max |f_se - f_se_ref| / F_max of each (method, dt) of the issue, and the runs themselves."""
    cases = {"euler": (2e-4, 1e-4), "rk4": (2e-4, 1e-4),
             "implicit": (1e-2, 5e-3, 2e-3, 1e-3, 2e-4, 1e-4),
             "bdf2": (1e-2, 1e-3, 2e-4, 1e-4)}
    f_max = float(vas.f_max[0])
    out = {}
    for method, dts in cases.items():
        for dt in dts:
            tr = run_step(vas, method, dt)
            stride = round(dt / DT_REF)
            ref_t = reference.t[::stride]
            assert tr.t.shape == ref_t.shape
            assert np.max(np.abs(tr.t - ref_t)) <= 1e-12
            err = float(np.max(np.abs(tr.f_se[:, 0] - reference.f_se[::stride, 0])) / f_max)
            out[method, dt] = (err, tr)
    return out


def test_reference_is_converged(vas, reference):
    # the same reference evaluated on a grid ten times finer agrees at the common times
    fine = run_step(vas, "reference", DT_REF / 10, record=["l_ce", "f_se"], every=10)
    assert fine.t.shape == reference.t.shape
    assert np.max(np.abs(fine.t - reference.t)) <= 1e-12
    assert np.max(np.abs(fine.f_se[:, 0] - reference.f_se[:, 0])) / vas.f_max[0] <= 1e-8
    assert np.max(np.abs(fine.l_ce[:, 0] - reference.l_ce[:, 0])) / vas.l_opt[0] <= 1e-8


def test_reference_run_is_the_step_response(vas, reference):
    # sanity of the protocol itself: the tendon force rises to near F_max and falls back
    f = reference.f_se[:, 0] / vas.f_max[0]
    t = reference.t
    assert np.all(np.isfinite(f))
    assert f[t < T_ON].max() < 0.05
    assert 0.9 < f[(t > 0.25) & (t < T_OFF)].min() <= f.max() <= 1.0
    assert f[-1] < 0.05


def test_euler_accuracy_and_first_order(errors):
    e_fine, e_coarse = errors["euler", 1e-4][0], errors["euler", 2e-4][0]
    assert e_fine <= 5e-3
    assert 1.6 <= e_coarse / e_fine <= 2.6


def test_rk4_accuracy_and_fourth_order(errors):
    e_fine, e_coarse = errors["rk4", 1e-4][0], errors["rk4", 2e-4][0]
    assert e_fine <= 1e-5
    assert math.log2(e_coarse / e_fine) > 3.3


def test_implicit_accuracy_and_first_order(errors):
    assert errors["implicit", 1e-3][0] <= 2e-2
    assert errors["implicit", 1e-4][0] <= 2e-3
    ratio = errors["implicit", 2e-4][0] / errors["implicit", 1e-4][0]
    assert 1.6 <= ratio <= 2.6


@pytest.mark.parametrize("dt", [2e-3, 5e-3, 1e-2])
def test_implicit_is_stable_at_large_steps(errors, vas, dt):
    err, tr = errors["implicit", dt]
    for field in tr.fields:
        assert np.all(np.isfinite(tr.data[field])), field
    assert err < 0.1
    assert np.all(tr.f_se >= 0.0) and np.all(tr.f_se <= 1.1 * vas.f_max[0])


def test_implicit_error_shrinks_with_the_step(errors):
    dts = (1e-2, 5e-3, 2e-3, 1e-3, 2e-4, 1e-4)
    errs = [errors["implicit", dt][0] for dt in dts]
    assert all(e1 < e0 for e0, e1 in zip(errs, errs[1:])), errs


# --- one step, straight through advance() ------------------------------------------------------


def _state(ms, l_mtu, a):
    a = np.full(len(ms), a, dtype=float)
    return a, equilibrium(ms, l_mtu, a).copy(), np.zeros(len(ms))


# the explicit methods are documented unsafe at a = 0 (mtu.EXPLICIT_A_MIN = 1e-6): not run there
FIXED_POINT_CASES = [(m, a) for m in ("euler", "rk4", "implicit", "bdf2") for a in (0.0, 0.01, 0.5, 1.0)
                     if not (a == 0.0 and m in ("euler", "rk4"))]


@pytest.mark.parametrize(("method", "a"), FIXED_POINT_CASES)
def test_one_step_from_equilibrium_stays_there(gh2010, l_mtu_for, method, a):
    # with u = a held and l_mtu fixed the static equilibrium is a fixed point of every method
    l_mtu = np.array([l_mtu_for(m, x, a) for m, x in zip(gh2010, np.linspace(0.5, 1.6, 7))])
    a_arr, l_ce, v_ce = _state(gh2010, l_mtu, a)
    l0 = l_ce.copy()
    dt = 1e-3
    decay = activation_decay(gh2010.packed, dt)
    history = start_history(METHODS[method], dt, l_ce, v_ce)
    for _ in range(20):
        advance(gh2010.packed, FORMULATIONS["gh2010"], METHODS[method], dt, decay, a_arr.copy(), l_mtu, l_mtu,
                a_arr, l_ce, v_ce, history)
    np.testing.assert_array_equal(a_arr, a)
    # implicit keeps it exactly; bdf2 up to the rounding of (4 l - l) / 3
    tol = {"implicit": 0.0, "bdf2": 1e-14}.get(method, 1e-9)
    assert np.max(np.abs(l_ce - l0) / gh2010.l_opt) <= tol
    assert np.max(np.abs(v_ce) / (gh2010.v_max * gh2010.l_opt)) <= max(tol, 1e-9)


@pytest.mark.parametrize("dt", [1e-4, 1e-3, 1e-2])
def test_implicit_at_zero_activation_is_spec_limit(vas, dt):
    # docs/model.md §5: at a = 0, outside the BE range, l_ce_new = max(l_mtu - l_slack, l_ce - v_max l_opt dt)
    m = vas[0]
    decay = activation_decay(vas.packed, dt)
    for l_ce0, slack_fibre in [(0.9, 0.7), (0.9, 0.89), (0.9, 0.95), (0.6, 0.55), (1.0, 0.3), (0.5, 0.99), (0.5, 0.3)]:
        a = np.zeros(1)
        l_ce = np.array([l_ce0 * m.l_opt])
        v_ce = np.zeros(1)
        l_mtu = np.array([m.l_slack + slack_fibre * m.l_opt])
        advance(vas.packed, 0, METHODS["implicit"], dt, decay, np.zeros(1), l_mtu, l_mtu, a, l_ce, v_ce,
                start_history(METHODS["implicit"], dt, l_ce, v_ce))
        expected = max(l_mtu[0] - m.l_slack, l_ce0 * m.l_opt - m.v_max * m.l_opt * dt, (1 - m.w) * m.l_opt)
        assert l_ce[0] == pytest.approx(expected, rel=1e-14), (l_ce0, slack_fibre)
        assert v_ce[0] == pytest.approx((expected - l_ce0 * m.l_opt) / dt, rel=1e-9, abs=1e-12)
        assert a[0] == 0.0


def test_advance_updates_state_in_place_and_only_its_muscles(gh2010):
    l_mtu = gh2010.l_opt + gh2010.l_slack
    a, l_ce, v_ce = _state(gh2010, l_mtu, 0.01)
    ids = (id(a), id(l_ce), id(v_ce))
    l_before = l_ce.copy()
    u = np.full(7, 0.01)
    u[3] = 1.0   # only VAS is excited
    decay = activation_decay(gh2010.packed, 1e-3)
    advance(gh2010.packed, 0, METHODS["implicit"], 1e-3, decay, u, l_mtu, l_mtu, a, l_ce, v_ce,
            start_history(METHODS["implicit"], 1e-3, l_ce, v_ce))
    assert (id(a), id(l_ce), id(v_ce)) == ids
    assert a[3] == pytest.approx(1.0 - 0.99 * math.exp(-0.1), rel=1e-14)
    assert l_ce[3] < l_before[3] and v_ce[3] < 0
    others = np.arange(7) != 3
    np.testing.assert_array_equal(l_ce[others], l_before[others])
    np.testing.assert_array_equal(v_ce[others], 0.0)


# --- bdf2: the second-order stiff method beside the implicit one ------------------------------


def test_bdf2_is_more_accurate_than_implicit_euler_on_the_step_test(errors):
    # lead's measurement: bdf2 5.1e-3 at 1 ms and 1.4e-4 at 0.1 ms (implicit 1.16e-2, 1.58e-3)
    for dt in (1e-3, 2e-4, 1e-4):
        assert errors["bdf2", dt][0] < 0.6 * errors["implicit", dt][0]
    assert errors["bdf2", 1e-4][0] <= 3e-4


def test_bdf2_is_stable_at_10_ms(errors):
    err, tr = errors["bdf2", 1e-2]
    assert np.all(np.isfinite(tr.f_se)) and err < 0.1


def test_bdf2_is_second_order_on_a_smooth_problem(vas):
    """Sinusoidal MTU length at held excitation: no excitation steps to break the order."""
    l0 = float(vas.l_opt[0] + 1.01 * vas.l_slack[0])

    def l_mtu(t):
        return l0 + 0.01 * np.sin(2 * np.pi * 3 * t)

    ref = simulate(vas, 0.5, 1e-4, l_mtu, 0.5, method="reference")
    err = {}
    for method in ("implicit", "bdf2"):
        for dt in (1e-3, 5e-4):
            tr = simulate(vas, 0.5, dt, l_mtu, 0.5, method=method)
            stride = round(dt / 1e-4)
            err[method, dt] = np.max(np.abs(tr.f_se[:, 0] - ref.f_se[::stride, 0])) / vas.f_max[0]
    order = {m: math.log2(err[m, 1e-3] / err[m, 5e-4]) for m in ("implicit", "bdf2")}
    assert 0.8 < order["implicit"] < 1.3
    assert order["bdf2"] > 1.6


def test_bdf2_keeps_static_equilibrium_and_the_zero_activation_limit(vas):
    l_mtu = float(vas.l_opt[0] + 1.01 * vas.l_slack[0])
    held = simulate(vas, 0.2, 1e-3, l_mtu, 0.3, method="bdf2")
    assert np.max(np.abs(held.l_ce - held.l_ce[0])) <= 1e-15
    runs = {a: simulate(vas, 0.2, 1e-3, lambda t: l_mtu - 0.02 * t, a, method="bdf2", a0=a)
            for a in (0.0, 1e-6, 1e-8)}
    assert np.all(np.isfinite(runs[0.0].l_ce))
    gap = {a: np.max(np.abs(runs[0.0].l_ce - runs[a].l_ce)) / vas.l_opt[0] for a in (1e-6, 1e-8)}
    # measured 1.1e-4 and 1.1e-5 l_opt: the gap closes as a -> 0
    assert gap[1e-8] < 3e-5 and gap[1e-8] < 0.3 * gap[1e-6]


def _fresh_loop(method: str):
    """The loop over muscles of one method in a new, uncached compiled function (so that its
    optimized IR can be read), called as ``steps(p, form, dt, decay, u, l_mtu, a, l_ce, v_ce,
    history)``."""
    import numba

    from myotendon._jit import FASTMATH
    from myotendon.integrate import advance_euler, advance_implicit, advance_rk4

    jit = numba.njit(fastmath=set(FASTMATH), error_model="numpy")
    if method == "euler":
        return jit(lambda p, form, dt, decay, u, l_mtu, a, l_ce, v_ce, history:
                   advance_euler(p, form, dt, u, l_mtu, a, l_ce, v_ce))
    if method == "rk4":
        return jit(lambda p, form, dt, decay, u, l_mtu, a, l_ce, v_ce, history:
                   advance_rk4(p, form, dt, u, l_mtu, l_mtu, a, l_ce, v_ce))
    return jit(lambda p, form, dt, decay, u, l_mtu, a, l_ce, v_ce, history:
               advance_implicit(p, form, dt, decay, u, l_mtu, a, l_ce, v_ce, history))


@pytest.mark.parametrize(("method", "form"), [("euler", "gh2010"), ("euler", "geyer2003"),
                                              ("rk4", "gh2010"), ("rk4", "geyer2003"),
                                              ("implicit", "gh2010")])
def test_loop_over_muscles_compiles_to_simd(gh2010, method, form):
    # The kernels' speed (benchmarks/kernel.py) rests on LLVM vectorizing their loops over
    # muscles; a branchy curve, a reference to the parameter array held across a branch or a
    # float reduction silently turns them back into scalar code, so the compiled IR is checked
    # for vector division.
    import re

    steps = _fresh_loop(method)
    n = len(gh2010)
    l_mtu = gh2010.l_opt + gh2010.l_slack
    a, v_ce = np.full(n, 0.5), np.zeros(n)
    l_ce = equilibrium(gh2010, l_mtu, a)
    dt = 1e-4
    history = start_history(METHODS[method], dt, l_ce, v_ce)
    steps(gh2010.packed, FORMULATIONS[form], dt, activation_decay(gh2010.packed, dt), np.ones(n),
          l_mtu, a, l_ce, v_ce, history)
    ir = steps.inspect_llvm(steps.signatures[0])
    assert re.search(r"fdiv [a-z ]*<\d+ x double>", ir), f"the {method} loop is not vectorized"
    assert np.all(np.isfinite(v_ce)) and np.all(v_ce < 0.0)


def test_implicit_simd_passes_compile_to_simd(gh2010):
    # advance_implicit calls its two SIMD passes as kernels of their own (their arrays marked as
    # not sharing memory): each must be vector code, read from a fresh, uncached compile
    import re

    import numba

    from myotendon import integrate
    from myotendon._jit import FASTMATH, NOALIAS

    if not NOALIAS:
        pytest.skip("this Numba has no noalias option: the passes compile, scalar")
    n, dt = len(gh2010), 1e-3
    l_mtu = gh2010.l_opt + gh2010.l_slack
    a = np.full(n, 0.5)
    l_ce, v_ce = equilibrium(gh2010, l_mtu, a), np.zeros(n)
    rows = list(start_history(METHODS["implicit"], dt, l_ce, v_ce))
    opts = dict(cache=False, fastmath=set(FASTMATH), error_model="numpy", _nrt=False, **NOALIAS)
    first = numba.njit(**opts)(integrate._simd_pass_1.py_func)
    second = numba.njit(**opts)(integrate._simd_pass_2.py_func)
    first(gh2010.packed, dt, activation_decay(gh2010.packed, dt), np.ones(n), l_mtu, a, l_ce,
          v_ce, *rows)
    second(gh2010.packed, dt, l_mtu, a, l_ce, v_ce, *rows, 0, n)
    for f in (first, second):
        ir = f.inspect_llvm(f.signatures[0])
        assert re.search(r"fdiv [a-z ]*<\d+ x double>", ir), f"{f.py_func.__name__} is scalar"


def test_implicit_with_a_short_history_takes_the_scalar_path(gh2010):
    # a history of two rows (as before the SIMD passes' scratch) must not be written past; it
    # starts Newton from the linear guess, so it solves the same steps to the solve's tolerance
    from myotendon.params import MuscleSet

    ms = MuscleSet([m.replace(name=f"{m.name}{j}") for j in range(3) for m in gh2010])
    n, dt = len(ms), 1e-3
    l_mtu = ms.l_opt + ms.l_slack
    a0 = np.full(n, 0.05)
    l_ce0, v_ce0 = equilibrium(ms, l_mtu, a0), np.zeros(n)
    decay = activation_decay(ms.packed, dt)
    code = METHODS["implicit"]
    runs = []
    for rows in (None, 2):
        a, l_ce, v_ce = a0.copy(), l_ce0.copy(), v_ce0.copy()
        history = start_history(code, dt, l_ce, v_ce)
        history = history if rows is None else history[:rows].copy()
        for k in range(50):
            u = np.full(n, 1.0 if k < 25 else 0.0)
            advance(ms.packed, 0, code, dt, decay, u, l_mtu, l_mtu * (1 - 1e-3 * k), a, l_ce, v_ce,
                    history)
        runs.append((l_ce, v_ce, a))
    (l_full, v_full, a_full), (l_short, v_short, a_short) = runs
    assert np.array_equal(a_full, a_short)
    assert np.all(np.abs(l_full - l_short) <= 1e-9 * ms.l_opt)
    assert np.all(np.abs(v_full - v_short) <= 1e-6 * ms.l_opt / dt)


@pytest.mark.parametrize("method", ["euler", "rk4", "implicit"])
def test_a_muscle_result_does_not_depend_on_its_neighbours(gh2010, method):
    # In a set, most muscles run in the SIMD body of the loop and the last few in its scalar
    # remainder; alone, a muscle runs in the remainder. Both must give the same bits.
    from myotendon.params import MuscleSet

    base = list(gh2010)
    big = MuscleSet([m.replace(name=f"{m.name}{j}") for j in range(5) for m in base])
    l_mtu = big.l_opt + big.l_slack
    u = np.where(np.arange(201)[:, None] < 100, 1.0, 0.05) * np.ones(len(big))
    together = simulate(big, 0.02, 1e-4, l_mtu, u, method=method, a0=0.05)
    for i in (0, 3, 17, len(big) - 1):
        alone = simulate(big.select([big.names[i]]), 0.02, 1e-4, l_mtu[i:i + 1], u[:, i:i + 1],
                         method=method, a0=0.05)
        assert np.array_equal(alone.f_se[:, 0], together.f_se[:, i])
        assert np.array_equal(alone.l_ce[:, 0], together.l_ce[:, i])


def test_implicit_simd_passes_agree_with_the_scalar_solver(gh2010):
    # advance_implicit runs Newton iterations for all muscles in vectorized passes and finishes
    # the ones still open in scalar code from where the passes left them; a muscle's new length
    # is the scalar solver's (implicit_l_ce) to the solve's tolerance (the two may round a fused
    # multiply-add differently, and then accept one iteration apart)
    from myotendon.integrate import implicit_l_ce, velocity_guess
    from myotendon.params import MuscleSet

    rng = np.random.default_rng(11)
    base = list(gh2010)
    ms = MuscleSet([m.replace(name=f"{m.name}{j}") for j in range(40) for m in base])
    n, dt = len(ms), 1e-3
    a0 = rng.choice([0.0, 1e-6, 0.01, 0.5, 1.0], n)
    l_mtu = (ms.l_opt + ms.l_slack) * rng.uniform(0.9, 1.1, n)
    u = rng.choice([0.0, 0.3, 1.0], n)
    for form in FORMULATIONS.values():
        l_ce = np.array([equilibrium(ms.select([nm]), l_mtu[i], a0[i])[0] for i, nm in enumerate(ms.names)]) \
            if form == FORMULATIONS["gh2010"] else ms.l_opt * rng.uniform(0.8, 1.2, n)
        v_ce = rng.uniform(-0.3, 0.3, n) * ms.l_opt * ms.v_max
        code = METHODS["implicit"]
        history = start_history(code, dt, l_ce, v_ce)
        history[0] = v_ce + rng.uniform(-0.05, 0.05, n) * ms.l_opt * ms.v_max
        decay = activation_decay(ms.packed, dt)
        a, l, v, h = a0.copy(), l_ce.copy(), v_ce.copy(), history.copy()
        l_new = l_mtu * (1.0 + rng.uniform(-0.01, 0.01, n))
        advance(ms.packed, form, code, dt, decay, u, l_mtu, l_new, a, l, v, h)
        for i in range(n):
            guess = velocity_guess(v_ce[i], history[0, i], history[6, i])
            expected = implicit_l_ce(ms.packed, i, form, dt, a[i], l_ce[i], guess, l_new[i])
            # both stop within ~2e-10 l_opt of the root (the quadratic acceptance's error)
            assert abs(l[i] - expected) <= 3e-10 * ms.l_opt[i], (form, i)
        assert np.array_equal(h[0], v_ce)
        assert np.allclose(v, (l - l_ce) / dt, rtol=1e-14, atol=0.0)


def test_the_quadratic_acceptance_stays_within_the_strict_solve_s_tolerance(gh2010):
    # an implicit step may take the Newton point once its step is below STEP_Q_TOL (no balance
    # evaluated there); over random states it must land where the strict tests alone do, to
    # within a few 1e-10 l_opt (the flat balance of a resting muscle whose tendon is just taut,
    # where the slope guard matters, is test_simulate's zero-activation limit)
    from myotendon.integrate import implicit_bracket
    from myotendon.mtu import STEP_Q_TOL, STEP_R_TOL, solve_balance
    from myotendon.params import MuscleSet

    rng = np.random.default_rng(5)
    ms = MuscleSet([m.replace(name=f"{m.name}{j}") for j in range(60) for m in gh2010])
    n, dt = len(ms), 1e-3
    a = rng.choice([0.0, 1e-6, 0.01, 0.2, 1.0], n)
    l_mtu = (ms.l_opt + ms.l_slack) * rng.uniform(0.85, 1.15, n)
    l_ce = ms.l_opt * rng.uniform(0.6, 1.4, n)
    v_guess = rng.uniform(-0.5, 0.5, n) * ms.l_opt * ms.v_max
    taken = 0
    for form in FORMULATIONS.values():
        for i in range(n):
            lo, hi, inv_h, closed = implicit_bracket(ms.packed, i, form, dt, a[i], l_ce[i],
                                                     l_mtu[i])
            if closed != 0:
                continue
            x0 = l_ce[i] + v_guess[i] * dt
            args = (ms.packed, i, form, l_mtu[i], a[i], l_ce[i], inv_h, lo, hi, x0, STEP_R_TOL)
            quick, it_q, _ = solve_balance(*args, STEP_Q_TOL)
            strict, it_s, _ = solve_balance(*args, 0.0)
            assert abs(quick - strict) <= 3e-10 * ms.l_opt[i], (form, i, quick - strict)
            assert it_q <= it_s
            taken += it_q < it_s
    assert taken > 100  # the acceptance did save evaluations here
