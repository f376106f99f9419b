r"""Umberger, Gerritsen & Martin (2003) / Umberger (2010), as OpenSim 4.6's ``Umberger2010MuscleMetabolicsProbe`` has it.

Rates per unit muscle mass [W/kg] first, then times the mass ``m`` [kg] (docs/energy.md §4).
Inputs as for :mod:`myotendon.energy.bhargava2004`, plus the muscle's ``v_max`` [l_opt/s] and
``l_opt`` [m]; the fibre velocity enters as ``v_n = v / l_opt`` [l_opt/s]:

- ``A = u`` if ``u > a``, else ``(u + a) / 2``;
- fast-twitch fraction ``1 - lam``; with ``use_Bhargava_recruitment_model`` (on by default)
  ``lam`` is replaced by ``u_slow / (u_slow + u_fast)`` (Bhargava's recruitment, see there;
  ``1`` at ``u = 0``, and its limit 0 where OpenSim would divide 0 by 0: ``lam = 0``, ``u < 1e-8``);
- activation and maintenance heat ``h_AM = 1.5 A^0.6 (128 (1 - lam) + 25)`` for ``L <= 1``, and
  ``1.5 A^0.6 (0.4 + 0.6 f_L) (128 (1 - lam) + 25)`` beyond (``aerobic_factor`` 1.5);
- shortening (``v_n <= 0``): ``h_S = 1.5 A^2 (lam min(-alpha_ST v_n, 100) - alpha_FT v_n (1 -
  lam))`` with ``alpha_ST = 100 / (v_max / 2.5)``, ``alpha_FT = 153 / v_max``; lengthening:
  ``h_S = 1.5 A (4 alpha_ST v_n)`` (``0.3 alpha_ST`` with ``include_negative_mechanical_work``
  off); either times ``f_L`` for ``L > 1``;
- work ``w = -max(F_act, 0) v / m`` (0 while lengthening with negative work off);
- ``forbid_negative_total_power``: a negative ``h_AM + h_S + w`` is added to ``h_S``;
- ``enforce_minimum_heat_rate_per_muscle``: with both heat terms on, ``h_AM + h_S >= 1 W/kg`` in
  the total; ``muscle_effort_scaling_factor`` multiplies ``u``, ``a`` and ``F_act``;
- basal ``B = basal_coefficient * body_mass ** basal_exponent`` (1.2 W/kg, exponent 1).

The model has one activation-and-maintenance term; it is returned in the activation slot, with
0 for maintenance. Each term is returned as OpenSim reports it with that term alone switched on.

Sources: OpenSim 4.6 ``Umberger2010MuscleMetabolicsProbe::computeProbeInputs`` (Tim Dorn);
Umberger BR, Gerritsen KGM, Martin PE (2003) Comput Methods Biomech Biomed Eng 6:99-111,
https://doi.org/10.1080/1025584031000091678; Umberger BR (2010) J R Soc Interface 7:1329-1340,
https://doi.org/10.1098/rsif.2010.0084.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from myotendon._jit import kernel

HALF_PI = math.pi / 2.0
MAX_SHORTENING_RATE = 100.0
"""Cap on the slow-twitch shortening heat [W/kg] (Umberger 2003)."""


class Umberger2010(NamedTuple):
    """Options of the Umberger 2010 model, named and defaulted as OpenSim 4.6's probe. Build it
    with :func:`myotendon.energy.umberger2010` (checked)."""

    activation_maintenance_rate_on: bool = True
    shortening_rate_on: bool = True
    basal_rate_on: bool = True
    mechanical_work_rate_on: bool = True
    enforce_minimum_heat_rate_per_muscle: bool = True
    use_Bhargava_recruitment_model: bool = True
    include_negative_mechanical_work: bool = True
    forbid_negative_total_power: bool = True
    aerobic_factor: float = 1.5
    muscle_effort_scaling_factor: float = 1.0
    basal_coefficient: float = 1.2
    basal_exponent: float = 1.0


@kernel(inline="always")
def umberger2010_rates(o, mass, lam, l_opt, v_max, u, a, l_norm, v_ce, f_active, f_l):
    """Rates [W] ``(h_AM, 0, S, W, total)`` of one muscle (the module docstring gives every
    term): ``o`` an :class:`Umberger2010`, ``mass`` [kg], ``lam`` the slow-twitch fraction,
    ``l_opt`` [m], ``v_max`` [l_opt/s]; the state ``u``, ``a``, ``l_norm`` [l_opt], ``v_ce``
    [m/s], ``f_active`` [N], ``f_l`` [1]."""
    s = o.muscle_effort_scaling_factor
    act = s * a
    exc = s * u
    f_act = s * f_active
    v_n = v_ce / l_opt
    big_a = exc if exc > act else (exc + act) / 2.0
    ratio = lam
    if o.use_Bhargava_recruitment_model:
        u_slow = ratio * math.sin(0.5 * math.pi * exc)
        u_fast = (1.0 - ratio) * (1.0 - math.cos(0.5 * math.pi * exc))
        den = u_slow + u_fast
        # OpenSim divides by 0 when lam = 0 and 1 - cos underflows (u < 1e-8): 0, the limit
        ratio = 1.0 if exc == 0.0 else (u_slow / den if den > 0.0 else 0.0)
    aer = o.aerobic_factor
    am0 = 128.0 * (1.0 - ratio) + 25.0
    if l_norm <= 1.0:
        h_am = aer * big_a ** 0.6 * am0
    else:
        h_am = aer * big_a ** 0.6 * ((0.4 * am0) + (0.6 * am0 * f_l))
    alpha_fast = 153.0 / v_max
    alpha_slow = 100.0 / (v_max / 2.5)
    if v_n <= 0.0:
        slow = -alpha_slow * v_n
        if slow > MAX_SHORTENING_RATE:
            slow = MAX_SHORTENING_RATE
        fast = alpha_fast * v_n * (1.0 - ratio)
        h_s = aer * big_a ** 2.0 * ((slow * ratio) - fast)
    else:
        factor = 4.0 if o.include_negative_mechanical_work else 0.3
        h_s = aer * big_a * (factor * alpha_slow * v_n)
    if l_norm > 1.0:
        h_s *= f_l
    if f_act < 0.0:
        f_act = 0.0
    if o.include_negative_mechanical_work or v_ce <= 0.0:
        w = -f_act * v_ce
    else:
        w = 0.0
    w /= mass
    if o.forbid_negative_total_power:
        before = h_am + h_s + w
        if before < 0.0:
            h_s -= before
    both = o.activation_maintenance_rate_on and o.shortening_rate_on
    if both:
        total = h_am + h_s
        if o.enforce_minimum_heat_rate_per_muscle and total < 1.0:
            total = 1.0
    else:
        total = 0.0
        if o.activation_maintenance_rate_on:
            total += h_am
        if o.shortening_rate_on:
            total += h_s
    if o.mechanical_work_rate_on:
        total += w
    return h_am * mass, 0.0, h_s * mass, w * mass, total * mass


def basal_rate(o: Umberger2010, body_mass: float) -> float:
    """Basal rate [W]: ``basal_coefficient * body_mass ** basal_exponent`` if on, else 0."""
    return float(o.basal_coefficient * body_mass ** o.basal_exponent) if o.basal_rate_on else 0.0
