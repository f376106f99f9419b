"""The sliding, pitching block both ground tests drop and push (Geyer's ground in
``test_ground.py``, MuJoCo's contact in ``test_contact.py``), and the step loop they run it with:
``mj_step1``, this step's applied forces from the force kind, ``mj_step2``."""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from myotendon.mujoco.ground import apply_forces_now
from myotendon.mujoco.simulator import engine_for

MASS, G = 60.0, 9.81
WEIGHT = MASS * G
POINTS = ["p0", "p1", "p2", "p3"]

BLOCK = f"""<mujoco><option timestep="0.001" integrator="Euler" gravity="0 0 -{G}">
<flag contact="disable" constraint="disable"/></option><size nuserdata="16"/>
<worldbody><body name="block">
<joint name="x" type="slide" axis="1 0 0"/><joint name="z" type="slide" axis="0 0 1"/>
<joint name="pitch" type="hinge" axis="0 1 0"/>
<inertial pos="0 0 0" mass="{MASS}" diaginertia="5 5 5"/>
<site name="p0" pos="-0.3 0 -0.1"/><site name="p1" pos="-0.1 0 -0.1"/>
<site name="p2" pos="0.1 0 -0.1"/><site name="p3" pos="0.3 0 -0.1"/>
</body></worldbody></mujoco>"""


def run_block(m, d, forces, n: int,
              before_step2: Callable | None = None, after_step2: Callable | None = None):
    """Step ``n`` times with the force kind ``forces``; returns the arrays of ``qpos``, ``qvel``,
    ``userdata`` after each step, then one array per reader: ``before_step2(m, d)`` called once
    the forces are applied, ``after_step2(m, d)`` once the step is done."""
    engine = engine_for(m, d)
    readers = [r for r in (before_step2, after_step2) if r is not None]
    rows = []
    for k in range(n):
        mujoco.mj_step1(m, d)
        d.qfrc_applied[:] = 0.0
        apply_forces_now(forces, engine, k)
        before = () if before_step2 is None else (before_step2(m, d),)
        mujoco.mj_step2(m, d)
        after = () if after_step2 is None else (after_step2(m, d),)
        rows.append((d.qpos.copy(), d.qvel.copy(), d.userdata.copy(), *before, *after))
    assert len(rows[0]) == 3 + len(readers)
    return tuple(np.array(a) for a in zip(*rows))
