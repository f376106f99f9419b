"""The energy protocol: metabolic heat and work rates against contraction velocity (docs/energy.md).

For each muscle, the fully excited and activated fibre (``u = a``) is put at ``l_opt`` and at a
grid of fibre velocities from fast shortening to fast lengthening; at each velocity the tendon
carries the fibre's force (the state an isokinetic contraction passes through at ``l_opt``, in
force balance, docs/model.md §1). The rates of every term of Wang 2012, Bhargava 2004 and
Umberger 2010 (with their default options) are evaluated at those states.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from myotendon import energy as _energy
from myotendon.experiments.common import _muscle_set, _number, _values, tendon_length
from myotendon.experiments.result import COLUMNS, ExperimentResult
from myotendon.mtu import formulation_code, mtu_forces
from myotendon.params import MusclesLike

DEFAULT_VELOCITIES = tuple(round(-1.0 + 0.05 * i, 10) for i in range(41))
"""Fibre velocities [v_max l_opt] of the sweep, -1 (v_max shortening) to 1, lengthening positive."""

MODELS = ("wang2012", "bhargava2004", "umberger2010")

COLUMNS.update({
    "model": ("", "metabolic model"),
    "rate_activation": ("W", "activation heat rate"),
    "rate_maintenance": ("W", "maintenance heat rate"),
    "rate_activation_maintenance": ("W", "activation and maintenance heat rate (Umberger)"),
    "rate_shortening": ("W", "shortening (and lengthening) heat rate"),
    "rate_work": ("W", "mechanical work rate of the contractile element"),
    "rate_total": ("W", "the muscle's total metabolic rate (with the model's floors)"),
    "rate_total_per_kg": ("W/kg", "total metabolic rate per kg of muscle"),
})


def energy(
    muscles: MusclesLike | None = None,
    velocities: ArrayLike = DEFAULT_VELOCITIES,
    *,
    a: float = 1.0,
    l_ce_norm: float = 1.0,
    formulation: str = "gh2010",
) -> ExperimentResult:
    """Heat and work rates [W] of each term against fibre velocity, for each muscle and model.

    Parameters: ``velocities`` in v_max l_opt (lengthening positive), each in [-1, 1];
    excitation and activation ``a`` in (0, 1]; the fibre at ``l_ce_norm`` [l_opt], in [0.5, 1.5].
    Metabolic parameters: :meth:`myotendon.energy.MetabolicParams.for_muscles` (the Wang 2012
    slow-twitch fractions by muscle name).

    Returns
    -------
    ExperimentResult
        Table ``points`` (muscle, model, v_ce, v_norm, force, rate_* columns; a term a model
        lacks is NaN); summary per muscle: mass, slow-twitch fraction, and per model the total at
        rest speed and at the fastest shortening and lengthening.

    >>> from myotendon.presets import geyer_herr_2010
    >>> r = energy(geyer_herr_2010().select(["VAS"]), velocities=[-0.5, 0.0, 0.5])
    >>> # F_CE (-v): 6000 N f_V(-0.5) 0.48 m/s shortening; negative work while lengthening
    >>> [round(float(w), 1) + 0.0 for w in r.select("points", model="bhargava2004")["rate_work"]]
    [411.4, 0.0, -4283.8]
    """
    ms = _muscle_set(muscles)
    formulation_code(formulation)  # unknown names fail before any work
    v_grid = _values("velocities", velocities, -1.0, 1.0, unit="v_max l_opt")
    a = _number("a", a, 0.0, 1.0)
    x = _number("l_ce_norm", l_ce_norm, 0.5, 1.5, low_open=False, unit="l_opt")
    mp = _energy.MetabolicParams.for_muscles(ms)
    n, k = len(ms), len(v_grid)
    v_ce = v_grid[:, None] * ms.v_max * ms.l_opt
    l_ce = np.broadcast_to(x * ms.l_opt, (k, n))
    # the tendon carries the fibre's force at each velocity: the balanced state at l_ce
    f = [mtu_forces(ms, l_mtu=l_ce[r] + ms.l_slack, l_ce=l_ce[r], v_ce=v_ce[r], a=a, formulation=formulation)
         for r in range(k)]
    fibre = np.array([fr["f_ce"] + fr["f_pe"] - fr["f_be"] for fr in f])
    l_mtu = l_ce + tendon_length(ms, fibre / ms.f_max)
    cols: dict[str, list[Any]] = {c: [] for c in ("muscle", "model", "v_ce", "v_norm", "force")}
    terms = ("activation", "maintenance", "activation_maintenance", "shortening", "work", "total")
    for t in terms:
        cols[f"rate_{t}"] = []
    cols["rate_total_per_kg"] = []
    per: dict[str, dict[str, Any]] = {m: {"mass_kg": float(mp.mass[j]), "slow_twitch": float(mp.slow_twitch[j])}
                                      for j, m in enumerate(ms.names)}
    for name in MODELS:
        r = _energy.state_rates(name, ms, mp, u=a, a=a, l_mtu=l_mtu, l_ce=l_ce, v_ce=v_ce, formulation=formulation)
        for j, m in enumerate(ms.names):
            cols["muscle"] += [m] * k
            cols["model"] += [name] * k
            cols["v_ce"] += v_ce[:, j].tolist()
            cols["v_norm"] += v_grid.tolist()
            cols["force"] += fibre[:, j].tolist()
            for t in terms:
                cols[f"rate_{t}"] += (r[t][:, j] if t in r else np.full(k, np.nan)).tolist()
            cols["rate_total_per_kg"] += (r["total"][:, j] / mp.mass[j]).tolist()
            tot = r["total"][:, j]
            per[m][f"{name}_total_isometric_W"] = float(np.interp(0.0, v_grid, tot)) if v_grid.min() <= 0 <= v_grid.max() else None
            per[m][f"{name}_total_fastest_shortening_W"] = float(tot[int(np.argmin(v_grid))])
            per[m][f"{name}_total_fastest_lengthening_W"] = float(tot[int(np.argmax(v_grid))])
    tables = {"points": {c: (np.array(v, dtype=str) if c in ("muscle", "model") else np.array(v, dtype=np.float64))
                         for c, v in cols.items()}}
    summary = {"description": "metabolic rates of each term against fibre velocity at l_opt, full excitation",
               "per_muscle": per}
    meta = {"velocities_norm": v_grid.tolist(), "a": a, "u": a, "l_ce_norm": x, "formulation": formulation,
            "models": list(MODELS), "model_options": "defaults (OpenSim 4.6 probes; SCONE for Wang 2012)"}
    return ExperimentResult("energy", ms.names, tables, summary, meta, ms)
