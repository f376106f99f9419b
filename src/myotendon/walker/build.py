"""A walker run put together: body, muscles, ground, limits, pushes, falls and reflexes.

>>> sim = walker_simulator(dt=0.001)
>>> sim.step(100), round(sim.time, 3)       # 0.1 s of Geyer's start
(0, 0.1)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from myotendon.control.gh2010 import GH2010Layout, GH2010Reflex
from myotendon.errors import ParameterError
from myotendon.mujoco.contact import mujoco_contact
from myotendon.mujoco.ground import U_FZ, U_STRIDE, geyer_ground, ground_params, site_pushes
from myotendon.mujoco.simulator import Simulator
from myotendon.mujoco.stages import force_list
from myotendon.walker.model import (
    BODY,
    GROUNDS,
    MUJOCO_CONTACT,
    G,
    LEGS,
    M_BODY,
    M_LEG,
    MUSCLES,
    POINTS,
    WalkerModel,
)

__all__ = ["GROUNDS", "OUT_ADR", "Push", "layout", "walker_forces", "walker_simulator"]

OUT_ADR = U_STRIDE * len(POINTS)
"""First userdata slot of the reflex law's recorded signals (after the ground's)."""

Push = tuple[float, float, float]
"""A push on the trunk's centre of mass: ``(horizontal force [N], start [s], duration [s])``."""


def layout(model: WalkerModel) -> GH2010Layout:
    """Where the reflex law finds its sensors in ``model``."""
    muscle = [[model.muscle_index(n, leg) for n in MUSCLES] for leg in LEGS]
    knee = [model.joint("knee", leg) for leg in LEGS]
    sites = [[model.sites[f"heel_{leg}"], model.sites[f"ball_{leg}"]] for leg in LEGS]
    fz = [[U_STRIDE * POINTS.index(f"{p}_{leg}") + U_FZ for p in ("heel", "ball")]
          for leg in LEGS]
    from myotendon.walker.model import ANGLE_MAP

    return GH2010Layout(np.array(muscle), np.array(knee), tuple(ANGLE_MAP["knee"]),
                        model.joint("trunk", "l"), np.array(sites), np.array(fz), M_LEG,
                        BODY["HAT"], G, OUT_ADR)


def walker_forces(model: WalkerModel, dt: float, ground: str = "geyer",
                  pushes: Sequence[Push] = ()) -> Any:
    """The applied forces of a walk: the pushes, then the ground and the soft limits --
    ``"geyer"``: Geyer's ground and the limits solved implicitly together, last; ``"mujoco"``:
    the limits (spring applied, damping as MuJoCo's implicit joint damping), then the readout of
    MuJoCo's contact forces, last (``docs/walker.md`` §5). ``model`` must have been built for
    the ground (``WalkerModel(ground=...)``)."""
    if ground not in GROUNDS:
        raise ParameterError(f"ground must be one of {list(GROUNDS)}, got {ground!r}")
    if model.ground != ground:
        raise ParameterError(f"the walker model was built for ground {model.ground!r}, not "
                             f"{ground!r}: use WalkerModel(ground={ground!r})")
    m = model.mj_model
    if ground == "mujoco":
        kinds = [model.soft_limits(), mujoco_contact(m, list(POINTS), MUJOCO_CONTACT)]
    else:
        params = ground_params(k_z=M_BODY * G / 0.01, k_x=M_BODY * G / 0.1)
        kinds = [geyer_ground(m, list(POINTS), params, dt, limits=model.limits())]
    if pushes:
        kinds.insert(0, site_pushes(m, dt, [("HAT_com", t0, dur, (f, 0.0, 0.0))
                                            for f, t0, dur in pushes]))
    return force_list(*kinds)


def walker_simulator(gains: Any = "2006", *, dt: float = 0.001, ground: str = "geyer",
                     speed: float = 1.3, pushes: Sequence[Push] = (), loop: str = "compiled",
                     model: WalkerModel | None = None, energy: Any = "wang2012",
                     pipeline: str | None = None) -> Simulator:
    """A :class:`~myotendon.mujoco.simulator.Simulator` of the walker at Geyer's start
    (``docs/walker.md``): reset, muscles in static equilibrium at activation 0.01, the reflex
    law's delay lines filled with the start; ``energy`` the metabolic model metered in the loop
    (a name or kind of :mod:`myotendon.energy`, or ``None`` for none); ``pipeline`` how MuJoCo
    is stepped (the simulator's option; default ``"lean"`` on Geyer's ground, where MuJoCo has
    no contact, constraint or actuator work to do, and ``"mujoco"`` on MuJoCo's contact)."""
    model = model or WalkerModel(ground=ground)
    falls, names = model.falls()
    if pipeline is None:
        pipeline = "lean" if ground == "geyer" else "mujoco"
    sim = Simulator(model, dt, forces=walker_forces(model, dt, ground, pushes),
                    termination=falls, termination_names=names, loop=loop, energy=energy,
                    energy_params=None if energy is None else model.metabolic_params(),
                    pipeline=pipeline)
    start = model.start(speed)
    sim.reset(GH2010Reflex(layout(model), gains), qpos0=start.qpos, qvel0=start.qvel,
              a0=np.full(model.n_muscles, start.a0))
    return sim
