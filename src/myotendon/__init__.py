"""myotendon: the Hill-type muscle-tendon model of Geyer et al. 2003 / Geyer & Herr 2010.

>>> import myotendon
>>> muscles = myotendon.presets.geyer_herr_2010()
>>> tr = myotendon.simulate(muscles.select(["SOL"]), duration=0.1, dt=0.001, l_mtu=0.30, u=1.0)
>>> tr.f_se.shape
(101, 1)
"""

from myotendon import curves, presets
from myotendon.errors import EquilibriumError, MyotendonError, ParameterError, PhysicalRangeWarning
from myotendon.mtu import equilibrium, fiber_velocity, mtu_forces
from myotendon.params import MuscleParams, MuscleSet
from myotendon.simulate import simulate
from myotendon.trajectory import Trajectory

__version__ = "0.1.0"

__all__ = [
    "EquilibriumError", "MuscleParams", "MuscleSet", "MyotendonError", "ParameterError",
    "PhysicalRangeWarning", "Trajectory", "curves", "equilibrium", "fiber_velocity", "mtu_forces", "presets", "simulate",
]
