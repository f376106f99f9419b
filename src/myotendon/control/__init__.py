"""Excitation sources for the coupled simulation (DESIGN "Layers": control, above mujoco).

Controllers here implement :class:`myotendon.mujoco.controllers.CompiledController`: they run
inside the compiled loop as its control stage (:mod:`myotendon.mujoco.stages`), with their
memory (delay lines, held outputs) in arrays that a snapshot carries over.

- :class:`LengthFeedback` (:mod:`myotendon.control.reflex`): a stretch reflex with a sensor delay;
- :mod:`myotendon.control.delay`: delay lines, exact in samples.

>>> import myotendon.mujoco as mm
>>> from myotendon.control import LengthFeedback
>>> arm = mm.load_builtin("planar_arm")
>>> res = arm.simulate(0.01, LengthFeedback(gain=2.0, u0=0.05, period=0.005))
>>> bool(res.muscles.u.min() >= 0.05)
True
"""

from __future__ import annotations

from myotendon.control.reflex import LengthFeedback

__all__ = ["LengthFeedback"]
