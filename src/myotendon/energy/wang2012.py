r"""Wang, Hamner, Delp & Koltun (2012), as SCONE implements it (``EffortMeasure::GetWang2012``).

Per muscle of mass ``m`` [kg] with slow-twitch fraction ``lam`` (docs/energy.md §2); all rates
in W:

- activation heat ``A = m [40 lam sin(pi u / 2) + 133 (1 - lam)(1 - cos(pi u / 2))]`` with the
  *excitation* ``u``;
- maintenance heat ``M = m g(L) [74 lam sin(pi a / 2) + 111 (1 - lam)(1 - cos(pi a / 2))]`` with
  the *activation* ``a`` and ``g(L) = 0.5`` for ``L < 0.5``, ``L`` for ``0.5 <= L < 1``,
  ``3 - 2 L`` for ``1 <= L < 1.5``, ``0`` beyond (``L = l_ce / l_opt``);
- shortening heat ``S = max(0, 0.25 F_SE (-v))`` with the muscle (tendon) force ``F_SE`` [N];
- work ``W = max(0, F_act (-v))``, the active fibre force's positive work only;
- total ``A + M + S + W`` (no floor, no clamp); basal ``B = 1.51 W/kg * body mass``
  (``basal_coefficient``), once for the body.

The heat constants 40, 133, 74, 111 W/kg are Bhargava's and are taken from the
:class:`~myotendon.energy.params.MetabolicParams` (those are their defaults).

Source: SCONE (T. Geijtenbeek) ``EffortMeasure::GetWang2012``; Wang JM, Hamner SR, Delp SL,
Koltun V (2012) ACM Trans Graph 31(4):25, https://doi.org/10.1145/2185520.2185521.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from myotendon._jit import kernel

HALF_PI = math.pi / 2.0

# fdlibm's minimax polynomials on [-pi/4, pi/4] (k_sin.c, k_cos.c): |sin r - r - r^3 S(r^2)|
# <= 2^-58 and |cos r - 1 + r^2/2 - r^4 C(r^2)| <= 2^-58 (Sun Microsystems 1993)
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11


class Wang2012(NamedTuple):
    """Options of the Wang 2012 model as SCONE runs it (it has none but the basal rate).
    Build it with :func:`myotendon.energy.wang2012` (checked)."""

    basal_coefficient: float = 1.51


@kernel(inline="always")
def sin_versin_half_pi(u):
    """``(sin(pi u / 2), 1 - cos(pi u / 2))`` for ``u`` in [0, 1], within a few ulp of each.

    Plain arithmetic (no call into the C library), so a loop over muscles that meters energy
    vectorizes (:mod:`myotendon._math` says why a call keeps it scalar). Method: with
    ``r = pi/2 min(u, 1 - u)`` in [0, pi/4] (``1 - u`` is exact for ``u >= 1/2``), fdlibm's
    minimax polynomials give ``sin r`` and the versine ``1 - cos r = r^2/2 - r^4 C(r^2)``
    summed directly, which does not cancel for small ``r``; for ``u > 1/2``, ``sin(pi u / 2)
    = 1 - versin r`` and ``1 - cos(pi u / 2) = 1 - sin r``. Exactly ``(0, 0)`` at ``u = 0`` and
    ``(1, 1)`` at ``u = 1``. Tested against :func:`math.sin` and ``2 sin^2(x/2)`` in
    ``tests/test_energy.py``.

    >>> s, v = sin_versin_half_pi(1.0 / 3.0)
    >>> abs(s - 0.5) < 1e-16, abs(v - (1.0 - math.cos(math.pi / 6.0))) < 1e-16
    (True, True)
    """
    low = u <= 0.5
    r = HALF_PI * (u if low else 1.0 - u)
    z = r * r
    sin_r = r + z * r * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    versin_r = 0.5 * z - z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))
    return (sin_r if low else 1.0 - versin_r), (versin_r if low else 1.0 - sin_r)


@kernel(inline="always")
def length_dependence(l_norm):
    """SCONE's maintenance-heat factor ``g(L)`` (the module docstring), ``L`` in l_opt."""
    if l_norm < 0.5:
        return 0.5
    if l_norm < 1.0:
        return l_norm
    if l_norm < 1.5:
        return -2.0 * l_norm + 3.0
    return 0.0


@kernel(inline="always")
def wang2012_rates(mass, lam, act_slow, act_fast, maint_slow, maint_fast, u, a, l_norm, v_ce,
                   f_active, f_tendon):
    """Rates [W] ``(A, M, S, W, total)`` of one muscle (the module docstring gives each):
    ``mass`` [kg], ``lam`` the slow-twitch fraction, the heat constants [W/kg]; ``u``, ``a``,
    ``l_norm`` [l_opt], ``v_ce`` [m/s], ``f_active`` and ``f_tendon`` [N]."""
    sin_u, versin_u = sin_versin_half_pi(u)
    sin_a, versin_a = sin_versin_half_pi(a)
    fa = act_slow * lam * sin_u + act_fast * (1.0 - lam) * versin_u
    fm = maint_slow * lam * sin_a + maint_fast * (1.0 - lam) * versin_a
    heat_a = mass * fa
    heat_m = mass * length_dependence(l_norm) * fm
    heat_s = max(0.0, 0.25 * f_tendon * -v_ce)
    work = max(0.0, f_active * -v_ce)
    return heat_a, heat_m, heat_s, work, heat_a + heat_m + heat_s + work


def basal_rate(o: Wang2012, body_mass: float) -> float:
    """Basal rate [W]: ``basal_coefficient * body_mass``."""
    return float(o.basal_coefficient * body_mass)
