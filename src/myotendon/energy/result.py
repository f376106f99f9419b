"""Energy of a run: rates integrated over time, total energy, average power, cost of transport.

Energies are the trapezoidal integrals of the rates over the recorded times (SCONE's
``Statistic`` with linear interpolation does the same), per term and per muscle; the basal rate
is constant and counts ``basal * duration``. The cost of transport is ``E / (body_mass *
distance)`` [J/(kg m)] (docs/energy.md §5).

>>> import numpy as np
>>> t = np.array([0.0, 0.5, 1.0])
>>> float(integrate_rates(t, np.array([[0.0], [2.0], [2.0]]))[0])
1.5
>>> cost_of_transport(240.0, body_mass=80.0, distance=1.0)
3.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from myotendon.energy.params import MetabolicParams, check_matches
from myotendon.energy.rates import Model, basal_rate, check_model, model, model_name, state_rates
from myotendon.errors import ParameterError, bad
from myotendon.params import MusclesLike, as_muscle_set


def integrate_rates(t: NDArray[np.float64], rate: NDArray[np.float64]) -> NDArray[np.float64]:
    """Trapezoidal integral over time of ``rate`` [W], shape ``(n_rec, ...)``, at times ``t``
    [s]: energies [J] of shape ``rate.shape[1:]`` (zero for fewer than two samples)."""
    t = np.asarray(t, dtype=np.float64)
    rate = np.asarray(rate, dtype=np.float64)
    if rate.shape[:1] != t.shape:
        raise ParameterError(f"rates must have one row per time ({t.shape[0]}), got shape {rate.shape}")
    if t.shape[0] < 2:
        return np.zeros(rate.shape[1:])
    dt = np.diff(t).reshape((-1,) + (1,) * (rate.ndim - 1))
    return np.sum(0.5 * dt * (rate[1:] + rate[:-1]), axis=0)


def cost_of_transport(energy: float, *, body_mass: float, distance: float) -> float:
    """Cost of transport [J/(kg m)]: metabolic ``energy`` [J] per body mass [kg] and distance [m]."""
    for name, v in (("body_mass", body_mass), ("distance", distance)):
        if not (isinstance(v, (int, float, np.floating)) and math.isfinite(v) and v > 0):
            raise bad(name, "finite and > 0", v)
    return float(energy) / (float(body_mass) * float(distance))


@dataclass(frozen=True)
class EnergyResult:
    """Metabolic rates and energies of a run.

    Attributes: ``model`` (its name) and ``options`` (the model kind); ``names`` of the muscles;
    ``t`` [s]; ``rates``, term -> ``(n_rec, n_muscles)`` [W] (``"total"``: each muscle's total,
    with the model's floors); ``energy``, term -> ``(n_muscles,)`` [J]; ``basal`` [W] (0 without
    a body mass); ``body_mass`` [kg] or None; ``duration`` [s].
    """

    model: str
    options: Any
    names: tuple[str, ...]
    t: NDArray[np.float64]
    rates: dict[str, NDArray[np.float64]]
    energy: dict[str, NDArray[np.float64]]
    basal: float
    body_mass: float | None
    duration: float
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def muscle_energy(self) -> NDArray[np.float64]:
        """Energy of each muscle [J] (its totals integrated)."""
        return self.energy["total"]

    @property
    def total_energy(self) -> float:
        """Metabolic energy of the run [J]: every muscle's total plus ``basal * duration``."""
        return float(np.sum(self.energy["total"])) + self.basal * self.duration

    @property
    def average_power(self) -> float:
        """Total energy per duration [W] (NaN for a run of zero duration)."""
        return self.total_energy / self.duration if self.duration > 0 else math.nan

    def cost_of_transport(self, distance: float, body_mass: float | None = None) -> float:
        """:func:`cost_of_transport` of :attr:`total_energy` over ``distance`` [m]; the body mass
        defaults to the one the result was made with."""
        mass = self.body_mass if body_mass is None else body_mass
        if mass is None:
            raise ParameterError("cost_of_transport needs a body_mass [kg]: none was given to the energy result")
        return cost_of_transport(self.total_energy, body_mass=mass, distance=distance)

    def summary(self) -> dict[str, Any]:
        """JSON-ready figures: totals, average power, energy per term and per muscle."""
        return {
            "model": self.model, "duration_s": self.duration, "body_mass_kg": self.body_mass,
            "basal_W": self.basal, "total_energy_J": self.total_energy, "average_power_W": self.average_power,
            "energy_J": {k: float(np.sum(v)) for k, v in self.energy.items()},
            "per_muscle_J": {m: {k: float(v[j]) for k, v in self.energy.items()} for j, m in enumerate(self.names)},
        }


def energy_result(m: Model, names: tuple[str, ...], t: NDArray[np.float64], rate: dict[str, NDArray[np.float64]],
                  body_mass: float | None, meta: dict[str, Any] | None = None) -> EnergyResult:
    """An :class:`EnergyResult` from rates sampled at times ``t`` (trapezoidal energies)."""
    basal = 0.0 if body_mass is None else basal_rate(m, body_mass)
    duration = float(t[-1] - t[0]) if len(t) else 0.0
    energy = {k: integrate_rates(t, v) for k, v in rate.items()}
    return EnergyResult(model_name(m), m, names, t, rate, energy, basal,
                        None if body_mass is None else float(body_mass), duration, dict(meta or {}))


_NEEDED = ("u", "a", "l_mtu", "l_ce", "v_ce")


def trajectory_energy(traj, muscles: MusclesLike, m: Model | str = "bhargava2004",
                      params: MetabolicParams | None = None, *, body_mass: float | None = None,
                      formulation: str | None = None) -> EnergyResult:
    """Metabolic rates and energy of a standalone :func:`myotendon.simulate` result, after the
    fact: the rates at every recorded state (:func:`~myotendon.energy.state_rates`), integrated
    with the trapezoidal rule over the recorded times (record every step for the closest
    integral). ``params`` defaults to :meth:`MetabolicParams.for_muscles`; ``body_mass`` [kg]
    adds the model's basal rate (a muscle alone has none); the formulation defaults to the one
    the trajectory records in its metadata.

    >>> from myotendon import simulate
    >>> from myotendon.presets import geyer_herr_2010
    >>> sol = geyer_herr_2010().select(["SOL"])
    >>> tr = simulate(sol, duration=0.5, dt=1e-3, l_mtu=0.30, u=1.0)
    >>> e = trajectory_energy(tr, sol, "umberger2010")
    >>> sorted(e.rates)
    ['activation_maintenance', 'shortening', 'total', 'work']
    """
    mod = model(m) if isinstance(m, str) else check_model(m)
    ms = as_muscle_set(muscles)
    if tuple(traj.names) != ms.names:
        raise ParameterError(f"the trajectory is of muscles {list(traj.names)}, not {list(ms.names)}")
    mp = MetabolicParams.for_muscles(ms) if params is None else params
    check_matches(mp, ms)
    missing = [f for f in _NEEDED if f not in traj.data]
    if missing:
        raise ParameterError(f"the trajectory must record {list(_NEEDED)} for its energy; missing {missing} "
                             "(simulate(..., record=None) records every field)")
    form = formulation or traj.meta.get("formulation", "gh2010")
    rate = state_rates(mod, ms, mp, u=traj.u, a=traj.a, l_mtu=traj.l_mtu, l_ce=traj.l_ce, v_ce=traj.v_ce,
                       formulation=form)
    return energy_result(mod, ms.names, np.asarray(traj.t, dtype=np.float64), rate, body_mass,
                         {"formulation": form, "source": "trajectory", "every": traj.meta.get("every")})
