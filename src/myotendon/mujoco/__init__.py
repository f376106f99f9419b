"""Muscles coupled to MuJoCo: tendons are the muscle paths, muscle tension is applied on them.

The public face::

    model = myotendon.mujoco.load("arm.xml", muscles="arm.toml")
    model.lengths(qpos)          # (n_muscles,) [m]
    model.moment_arms(qpos)      # (n_muscles, n_dof) [m], positive where tension increases q
    result = model.simulate(duration, excitation)
    result.t, result.qpos, result.qvel, result.joint_names, result.muscles, result.moment_arms

Modules: :mod:`~myotendon.mujoco.model` (loading, geometry at a pose, ``simulate``),
:mod:`~myotendon.mujoco.loop` (the coupled time loop and its scheme),
:mod:`~myotendon.mujoco._capi` (MuJoCo's C step functions for Numba),
:mod:`~myotendon.mujoco.table` (muscle tables), :mod:`~myotendon.mujoco.controllers`
(the closed-loop interface; concrete controllers are in :mod:`myotendon.control`, the layer
above) and :mod:`~myotendon.mujoco.result`. The figures and the animation of a run are in
:mod:`myotendon.viz` (``viz.coupled``, ``viz.animate``), the ``myotendon run`` command in
:mod:`myotendon.cli.run`: the rooms at the top, which look down on this one.

Inside this package ``import mujoco`` is the MuJoCo package itself (absolute imports).

>>> import myotendon.mujoco as mm
>>> arm = mm.load_builtin("planar_arm")
>>> arm.moment_arms().shape == (arm.n_muscles, arm.n_dof)
True
"""

from __future__ import annotations

from myotendon.mujoco.controllers import Controller, ModelState
from myotendon.mujoco.model import (
    BUILTIN,
    MusculoskeletalModel,
    builtin_paths,
    load,
    load_builtin,
    read_spec,
)
from myotendon.mujoco.result import SimulationResult
from myotendon.mujoco.table import MuscleTable, load_table

__all__ = [
    "BUILTIN", "Controller", "ModelState", "MuscleTable",
    "MusculoskeletalModel", "SimulationResult", "builtin_paths", "load", "load_builtin",
    "load_table", "read_spec",
]
