"""Tests of ``myotendon.activation`` (docs/model.md §3): the rate, its exact update and ``tau_deact``."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from myotendon import simulate
from myotendon.activation import activation_decay, activation_exact, activation_rate, activation_step
from myotendon.params import MuscleParams, MuscleSet

TAU, TAU_D = 0.01, 0.04


def test_rate_is_u_minus_a_over_tau():
    assert activation_rate(1.0, 0.0, TAU, TAU_D) == pytest.approx(100.0, rel=1e-15)
    assert activation_rate(0.7, 0.2, TAU, TAU_D) == pytest.approx(50.0, rel=1e-15)
    assert activation_rate(0.3, 0.3, TAU, TAU_D) == 0.0


def test_tau_deact_is_used_while_u_below_a():
    # deactivating: (u - a) / tau_deact, activating: (u - a) / tau
    assert activation_rate(0.0, 0.5, TAU, TAU_D) == pytest.approx(-0.5 / TAU_D, rel=1e-15)
    assert activation_rate(0.49, 0.5, TAU, TAU_D) == pytest.approx(-0.01 / TAU_D, rel=1e-13)
    assert activation_rate(0.51, 0.5, TAU, TAU_D) == pytest.approx(0.01 / TAU, rel=1e-13)
    assert activation_exact(0.0, 0.5, 0.01, TAU, TAU_D) == pytest.approx(0.5 * math.exp(-0.01 / TAU_D), rel=1e-15)
    assert activation_exact(1.0, 0.5, 0.01, TAU, TAU_D) == pytest.approx(1.0 - 0.5 * math.exp(-1.0), rel=1e-15)


@pytest.mark.parametrize(("u", "a0"), [(1.0, 0.0), (0.01, 1.0), (0.3, 0.8), (0.9, 0.05), (0.4, 0.4)])
@pytest.mark.parametrize("dt", [1e-4, 1e-3, 0.01, 0.05])
def test_exact_update_matches_the_ode_solution(u, a0, dt):
    sol = solve_ivp(lambda t, a: [activation_rate(u, a[0], TAU, TAU_D)], (0.0, dt), [a0],
                    method="DOP853", rtol=1e-12, atol=1e-14)
    assert activation_exact(u, a0, dt, TAU, TAU_D) == pytest.approx(sol.y[0, -1], rel=1e-10, abs=1e-13)
    # ...which is the closed form u + (a0 - u) exp(-dt / tau), tau chosen by the direction
    tau = TAU if u >= a0 else TAU_D
    assert activation_exact(u, a0, dt, TAU, TAU_D) == pytest.approx(u + (a0 - u) * math.exp(-dt / tau), rel=1e-15)


def test_exact_update_composes_and_never_crosses_u(rng):
    for _ in range(200):
        u, a = rng.uniform(0, 1, 2)
        dt = rng.uniform(1e-5, 0.1)
        one = activation_exact(u, a, 2 * dt, TAU, TAU_D)
        two = activation_exact(u, activation_exact(u, a, dt, TAU, TAU_D), dt, TAU, TAU_D)
        assert one == pytest.approx(two, rel=1e-12, abs=1e-15)
        assert min(u, a) <= one <= max(u, a)


def test_decay_factors_and_step_agree_with_exact():
    ms = MuscleSet([
        MuscleParams("A", 1.0, 0.1, 0.2, 10.0, tau=0.01),
        MuscleParams("B", 1.0, 0.1, 0.2, 10.0, tau=0.02, tau_deact=0.06),
    ])
    dt = 1e-3
    decay = activation_decay(ms.packed, dt)
    assert decay.shape == (2, 2)
    np.testing.assert_allclose(decay, [[math.exp(-0.1), math.exp(-0.05)], [math.exp(-0.1), math.exp(-dt / 0.06)]],
                               rtol=1e-15)
    for i, m in enumerate(ms):
        for u, a in [(1.0, 0.2), (0.0, 0.7), (0.5, 0.5)]:
            assert activation_step(u, a, decay, i) == pytest.approx(
                activation_exact(u, a, dt, m.tau, m.tau_deact), rel=1e-15, abs=1e-16)


def _up_down(dt: float, n_steps: int, k_off: int) -> np.ndarray:
    k = np.arange(n_steps + 1)
    return np.where(k < k_off, 1.0, 0.0)[:, None]


def test_simulated_activation_is_exact_with_tau_deact():
    # implicit method: a_k is the exact solution at the step times, rise with tau, fall with tau_deact
    m = MuscleParams("VAS", 6000.0, 0.08, 0.23, 12.0, tau=0.01, tau_deact=0.04)
    dt, n_steps, k_off = 1e-3, 200, 100
    tr = simulate(m, n_steps * dt, dt, 0.31, _up_down(dt, n_steps, k_off), a0=0.0)
    t = tr.t
    rise = 1.0 - np.exp(-t[: k_off + 1] / 0.01)
    np.testing.assert_allclose(tr.a[: k_off + 1, 0], rise, rtol=1e-12, atol=1e-14)
    fall = rise[-1] * np.exp(-(t[k_off:] - t[k_off]) / 0.04)
    np.testing.assert_allclose(tr.a[k_off:, 0], fall, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("method", ["euler", "rk4"])
def test_explicit_methods_use_tau_deact_while_deactivating(method):
    m = MuscleParams("VAS", 6000.0, 0.08, 0.23, 12.0, tau=0.01, tau_deact=0.04)
    dt, n_steps = 1e-3, 100
    with pytest.warns(RuntimeWarning, match=f"method '{method}' with activation or excitation 0.0 < 1e-06"):
        tr = simulate(m, n_steps * dt, dt, 0.31, 0.0, method=method, a0=1.0)
    k = np.arange(n_steps + 1)
    # the linear ODE a' = -a / tau_deact: Euler multiplies by (1 - h), RK4 by its 4th-order polynomial
    h = dt / 0.04
    factor = 1 - h if method == "euler" else 1 - h + h**2 / 2 - h**3 / 6 + h**4 / 24
    np.testing.assert_allclose(tr.a[:, 0], factor**k, rtol=1e-12)


def test_excitation_is_clamped_before_it_drives_activation():
    m = MuscleParams("VAS", 6000.0, 0.08, 0.23, 12.0)
    over = simulate(m, 0.05, 1e-3, 0.31, 1.7, a0=0.0)
    unit = simulate(m, 0.05, 1e-3, 0.31, 1.0, a0=0.0)
    np.testing.assert_array_equal(over.a, unit.a)
    assert np.all(over.a <= 1.0)
    under = simulate(m, 0.05, 1e-3, 0.31, -0.5, a0=0.5)
    zero = simulate(m, 0.05, 1e-3, 0.31, 0.0, a0=0.5)
    np.testing.assert_array_equal(under.a, zero.a)
    assert np.all(under.a >= 0.0)
