"""The closed-loop interface of the coupled simulation: what a controller sees and returns.

Open loop needs nothing here: :meth:`~myotendon.mujoco.model.MusculoskeletalModel.simulate`
takes a scalar, an array or a callable ``t -> u`` directly, and the compiled loop runs them
without Python per step. Closed loop is a :class:`Controller`: an object called with the
current :class:`ModelState` every ``period`` seconds, whose output is held until the next
call (the compiled loop runs the steps in between; ``period=None`` calls it every step).

A :class:`CompiledController` runs inside the compiled loop instead, as the control stage of
:mod:`myotendon.mujoco.stages`: it hands the loop a kind (a ``NamedTuple`` of its gains and
its state, such as delay lines) whose implementation is registered in
:data:`myotendon.mujoco.stages.CONTROLLERS`, so no Python runs per step at any period.

Only the interfaces live in this layer; concrete controllers (reflexes, patterns) are the
control layer above it, :mod:`myotendon.control` (e.g. :class:`myotendon.control.LengthFeedback`).

>>> class Constant(Controller):
...     def __call__(self, state: ModelState):
...         return 0.1
>>> Constant().period is None
True
"""

from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from myotendon.params import MuscleSet

__all__ = ["CompiledController", "ControlContext", "Controller", "ModelState"]


@dataclass(frozen=True)
class ModelState:
    """What a controller sees at time ``t`` [s] (copies; changing them changes nothing).

    ``qpos`` (nq,) and ``qvel`` (nv,) as in MuJoCo; per muscle, shape ``(n_muscles,)``:
    ``l_mtu`` and ``v_mtu`` MuJoCo's tendon length [m] and lengthening speed [m/s], ``a``
    activation, ``l_ce`` fibre length [m], ``v_ce`` fibre velocity [m/s], ``f_se`` the tension
    applied over the last step [N]; ``names``, ``joint_names`` and the ``muscles`` parameters.
    """

    t: float
    qpos: NDArray[np.float64]
    qvel: NDArray[np.float64]
    l_mtu: NDArray[np.float64]
    v_mtu: NDArray[np.float64]
    a: NDArray[np.float64]
    l_ce: NDArray[np.float64]
    v_ce: NDArray[np.float64]
    f_se: NDArray[np.float64]
    names: tuple[str, ...]
    joint_names: tuple[str, ...]
    muscles: MuscleSet


class Controller(abc.ABC):
    """Closed-loop excitation: ``controller(state) -> u``, shape ``(n_muscles,)`` or scalar.

    Implementer contract:

    1. :meth:`__call__` takes a :class:`ModelState` and returns excitations (clamped to
       [0, 1] by the caller); it must not keep references to the state's arrays expecting
       them to change (they are copies).
    2. ``period`` [s] is the time between calls, or ``None`` for every step; the output is
       held in between.
    3. At ``t = 0`` it is called twice when the simulation's ``a0`` is not given: first with
       the passive state (``a = 0``, fibres in equilibrium) to choose the initial activation,
       then with the equilibrium state at that activation.
    """

    period: float | None = None

    @abc.abstractmethod
    def __call__(self, state: ModelState) -> ArrayLike:
        """Excitations for the coming ``period``."""


@dataclass(frozen=True)
class ControlContext:
    """What a :class:`CompiledController` is built for: the muscles, the step ``dt`` [s], and
    the model's names (muscles, joints, dofs)."""

    muscles: MuscleSet
    dt: float
    names: tuple[str, ...]
    joint_names: tuple[str, ...]
    dof_names: tuple[str, ...]


class CompiledController(abc.ABC):
    """Closed-loop excitation computed inside the compiled loop (no Python per step).

    Implementer contract:

    1. :meth:`kind` returns a fresh ``NamedTuple`` holding the controller's constants and its
       state arrays (delay lines, held outputs), built for a :class:`ControlContext`; a function
       ``f(ctrl, k, engine, muscles, state) -> n_clamped`` registered for its class in
       :data:`myotendon.mujoco.stages.CONTROLLERS` writes the excitations ``state.u`` held over
       step ``k``, clamped to [0, 1], and returns how many it had to clamp.
    2. :meth:`prime` fills the kind's state from the state at the start (delay lines hold the
       starting values); it runs once, before the first step.
    3. The state arrays are the whole memory of the controller: a run resumed from a snapshot
       copies them and continues bitwise as if it had never stopped.
    """

    @abc.abstractmethod
    def kind(self, context: ControlContext):
        """The compiled controller's ``NamedTuple``."""

    def prime(self, kind, state, context: ControlContext) -> None:
        """Fill ``kind``'s memory from the muscle state at the start (default: nothing)."""
