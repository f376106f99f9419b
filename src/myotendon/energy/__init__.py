"""Muscle metabolic energy: Wang 2012 (as SCONE has it), Bhargava 2004 and Umberger 2010 (as
OpenSim 4.6's probes have them), as compiled rate kernels of muscle state (docs/energy.md).

- models: :func:`wang2012`, :func:`bhargava2004`, :func:`umberger2010` (or :func:`model` by
  name) build a checked model kind with its options;
- parameters per muscle: :class:`MetabolicParams` (mass, slow-twitch fraction, specific
  tension, density, heat constants);
- rates: :func:`rates` (from the quantities a muscle reports), :func:`state_rates` (from the
  state of our muscles), :func:`basal_rate`;
- energy of a run: :func:`trajectory_energy` (a standalone :func:`myotendon.simulate` result)
  and :func:`integrate_rates`; :class:`EnergyResult` with total energy, average power and
  :meth:`EnergyResult.cost_of_transport`.

>>> from myotendon import energy, simulate
>>> from myotendon.presets import geyer_herr_2010
>>> vas = geyer_herr_2010().select(["VAS"])
>>> tr = simulate(vas, duration=0.2, dt=1e-3, l_mtu=0.31, u=1.0)
>>> e = energy.trajectory_energy(tr, vas, energy.bhargava2004())
>>> sorted(e.energy), e.duration
(['activation', 'maintenance', 'shortening', 'total', 'work'], 0.2)
"""

from myotendon.energy.bhargava2004 import Bhargava2004
from myotendon.energy.params import WANG2012_SLOW_TWITCH, MetabolicParams, muscle_mass
from myotendon.energy.rates import (
    basal_rate,
    bhargava2004,
    model,
    model_name,
    rates,
    state_rates,
    terms,
    umberger2010,
    wang2012,
)
from myotendon.energy.meter import EnergyMeter, energy_meter, meter_result
from myotendon.energy.result import EnergyResult, cost_of_transport, integrate_rates, trajectory_energy
from myotendon.energy.umberger2010 import Umberger2010
from myotendon.energy.wang2012 import Wang2012

__all__ = [
    "Bhargava2004", "EnergyMeter", "EnergyResult", "MetabolicParams", "Umberger2010", "WANG2012_SLOW_TWITCH", "Wang2012",
    "basal_rate", "bhargava2004", "cost_of_transport", "energy_meter", "integrate_rates", "meter_result", "model",
    "model_name", "muscle_mass", "rates", "state_rates", "terms", "trajectory_energy", "umberger2010", "wang2012",
]
