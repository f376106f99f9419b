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


class Wang2012(NamedTuple):
    """Options of the Wang 2012 model as SCONE runs it (it has none but the basal rate).
    Build it with :func:`myotendon.energy.wang2012` (checked)."""

    basal_coefficient: float = 1.51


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
    fa = act_slow * lam * math.sin(HALF_PI * u) + act_fast * (1.0 - lam) * (1.0 - math.cos(HALF_PI * u))
    fm = maint_slow * lam * math.sin(HALF_PI * a) + maint_fast * (1.0 - lam) * (1.0 - math.cos(HALF_PI * a))
    heat_a = mass * fa
    heat_m = mass * length_dependence(l_norm) * fm
    heat_s = max(0.0, 0.25 * f_tendon * -v_ce)
    work = max(0.0, f_active * -v_ce)
    return heat_a, heat_m, heat_s, work, heat_a + heat_m + heat_s + work


def basal_rate(o: Wang2012, body_mass: float) -> float:
    """Basal rate [W]: ``basal_coefficient * body_mass``."""
    return float(o.basal_coefficient * body_mass)
