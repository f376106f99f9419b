r"""Bhargava, Pandy & Anderson (2004), as OpenSim 4.6's ``Bhargava2004MuscleMetabolicsProbe`` has it.

Per muscle of mass ``m`` [kg] with slow-twitch fraction ``lam`` (docs/energy.md §3), from the
excitation ``u``, the activation ``a``, the fibre length ``L = l_ce / l_opt``, the fibre
velocity ``v`` [m/s] (lengthening positive), the active fibre force ``F_act`` [N] (``a f_L f_V
F_max``), the passive fibre force ``F_pas`` [N] and the active force-length factor ``f_L``; all
rates in W:

- recruitment: ``u_slow = lam sin(pi u / 2)``, ``u_fast = (1 - lam)(1 - cos(pi u / 2))``;
- activation heat ``A = m (A_slow u_slow + A_fast u_fast)`` (the decay function is 1, as in
  OpenSim);
- maintenance heat ``M = m g(L) (M_slow u_slow + M_fast u_fast)``: the *excitation's*
  recruitment again, and ``g`` a piecewise-linear curve through ``(0, 0.5), (0.5, 0.5), (1, 1),
  (1.5, 0), (2, 0)``, extrapolated with its end slopes (settable: :attr:`Bhargava2004.curve_x`,
  ``curve_y``);
- shortening heat ``S = -alpha v`` with ``alpha = 0.25 F`` while ``v <= 0`` and ``0`` while
  lengthening, ``F = F_act + F_pas`` the fibre force (no pennation projection); with
  ``use_force_dependent_shortening_prop_constant``, ``alpha = 0.16 F_iso + 0.18 F`` while
  ``v <= 0`` and ``0.157 F`` while lengthening (a negative heat), ``F_iso = a f_L F_max``;
- mechanical work ``W = -F_act v`` (active force only); with
  ``include_negative_mechanical_work`` off, ``0`` while lengthening;
- ``forbid_negative_total_power``: when ``A + M + S + W < 0`` the shortfall is added to ``S``
  (computed from every term, whichever are on);
- ``enforce_minimum_heat_rate_per_muscle``: with all three heat terms on, ``A + M + S`` is at
  least ``1 W/kg * m`` in the muscle's total (the terms themselves are not changed);
- ``muscle_effort_scaling_factor`` multiplies ``u``, ``a`` and ``F_act`` first;
- basal ``B = basal_coefficient * body_mass ** basal_exponent`` (1.2 W/kg, exponent 1).

The muscle's total is the (floored) heat of the terms that are on plus the work if on. Each term
is returned as OpenSim reports it with that term alone switched on.

Source: OpenSim 4.6 ``Bhargava2004MuscleMetabolicsProbe::computeProbeInputs`` (Tim Dorn);
Bhargava LJ, Pandy MG, Anderson FC (2004) J Biomech 37:81-88,
https://doi.org/10.1016/S0021-9290(03)00239-2.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from myotendon._jit import kernel

CURVE_X = (0.0, 0.5, 1.0, 1.5, 2.0)
CURVE_Y = (0.5, 0.5, 1.0, 0.0, 0.0)
"""OpenSim's default ``normalized_fiber_length_dependence_on_maintenance_rate`` [1 vs l_opt]."""

TINY_NUMBER = 1e-7
"""Floor on a segment's width in OpenSim's ``PiecewiseLinearFunction`` slopes."""
ROUNDOFF_ERROR = 2e-13
"""OpenSim's ``EQUAL_WITHIN_ERROR`` tolerance, at which an end point's value is returned."""

HALF_PI = math.pi / 2.0


class Bhargava2004(NamedTuple):
    """Options of the Bhargava 2004 model, named and defaulted as OpenSim 4.6's probe.

    Build it with :func:`myotendon.energy.bhargava2004` (checked); ``curve_b`` holds the
    segment slopes of the maintenance curve, as OpenSim computes them.
    """

    activation_rate_on: bool = True
    maintenance_rate_on: bool = True
    shortening_rate_on: bool = True
    basal_rate_on: bool = True
    mechanical_work_rate_on: bool = True
    enforce_minimum_heat_rate_per_muscle: bool = True
    use_force_dependent_shortening_prop_constant: bool = False
    include_negative_mechanical_work: bool = True
    forbid_negative_total_power: bool = True
    muscle_effort_scaling_factor: float = 1.0
    basal_coefficient: float = 1.2
    basal_exponent: float = 1.0
    curve_x: NDArray[np.float64] = np.array(CURVE_X)
    curve_y: NDArray[np.float64] = np.array(CURVE_Y)
    curve_b: NDArray[np.float64] = np.array([0.0, 1.0, -2.0, 0.0, 0.0])


def curve_slopes(x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
    """Slopes of a piecewise-linear curve, one per point, the last repeated (OpenSim's
    ``PiecewiseLinearFunction::calcCoefficients``)."""
    b = np.empty(len(x))
    for i in range(len(x) - 1):
        b[i] = (y[i + 1] - y[i]) / max(TINY_NUMBER, x[i + 1] - x[i])
    b[-1] = b[-2]
    return b


@kernel(inline="always")
def piecewise_linear(x_pts, y_pts, b, x):
    """OpenSim's ``PiecewiseLinearFunction::calcValue`` at ``x``: linear between the points,
    extrapolated with the end slopes ``b[0]`` and ``b[-1]``; the segment found by the same
    bisection, so the value rounds as OpenSim's does."""
    n = x_pts.shape[0]
    if x < x_pts[0]:
        return y_pts[0] + (x - x_pts[0]) * b[0]
    if x > x_pts[n - 1]:
        return y_pts[n - 1] + (x - x_pts[n - 1]) * b[n - 1]
    if abs(x - x_pts[0]) <= ROUNDOFF_ERROR:
        return y_pts[0]
    if abs(x - x_pts[n - 1]) <= ROUNDOFF_ERROR:
        return y_pts[n - 1]
    i, j = 0, n
    k = 0
    while True:
        k = (i + j) // 2
        if x < x_pts[k]:
            j = k
        elif x > x_pts[k + 1]:
            i = k
        else:
            break
    return y_pts[k] + (x - x_pts[k]) * b[k]


@kernel(inline="always")
def bhargava2004_rates(o, mass, lam, act_slow, act_fast, maint_slow, maint_fast, f_max,
                       u, a, l_norm, v_ce, f_active, f_passive, f_l):
    """Rates [W] ``(A, M, S, W, total)`` of one muscle (see the module docstring for every
    term): ``o`` a :class:`Bhargava2004`, ``mass`` [kg], ``lam`` the slow-twitch fraction, the
    heat constants [W/kg], ``f_max`` [N]; the state ``u``, ``a``, ``l_norm`` [l_opt],
    ``v_ce`` [m/s], ``f_active`` and ``f_passive`` [N], ``f_l`` [1]."""
    s = o.muscle_effort_scaling_factor
    act = s * a
    exc = s * u
    f_act = s * f_active
    f_fibre = f_act + f_passive
    u_slow = lam * math.sin(HALF_PI * exc)
    u_fast = (1.0 - lam) * (1.0 - math.cos(HALF_PI * exc))
    f_iso = act * f_l * f_max
    heat_a = mass * 1.0 * ((act_slow * u_slow) + (act_fast * u_fast))
    g = piecewise_linear(o.curve_x, o.curve_y, o.curve_b, l_norm)
    heat_m = mass * g * ((maint_slow * u_slow) + (maint_fast * u_fast))
    if o.use_force_dependent_shortening_prop_constant:
        alpha = (0.16 * f_iso) + (0.18 * f_fibre) if v_ce <= 0.0 else 0.157 * f_fibre
    else:
        alpha = 0.25 * f_fibre if v_ce <= 0.0 else 0.0
    heat_s = -alpha * v_ce
    if o.include_negative_mechanical_work or v_ce <= 0.0:
        work = -f_act * v_ce
    else:
        work = 0.0
    if o.forbid_negative_total_power:
        before = heat_a + heat_m + heat_s + work
        if before < 0.0:
            heat_s -= before
    all_heat = o.activation_rate_on and o.maintenance_rate_on and o.shortening_rate_on
    if all_heat:
        total = heat_a + heat_m + heat_s
        if o.enforce_minimum_heat_rate_per_muscle and total < 1.0 * mass:
            total = 1.0 * mass
    else:
        total = 0.0
        if o.activation_rate_on:
            total += heat_a
        if o.maintenance_rate_on:
            total += heat_m
        if o.shortening_rate_on:
            total += heat_s
    if o.mechanical_work_rate_on:
        total += work
    return heat_a, heat_m, heat_s, work, total


def basal_rate(o: Bhargava2004, body_mass: float) -> float:
    """Basal rate [W]: ``basal_coefficient * body_mass ** basal_exponent`` if on, else 0."""
    return float(o.basal_coefficient * body_mass ** o.basal_exponent) if o.basal_rate_on else 0.0
