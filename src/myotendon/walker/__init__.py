"""The Geyer & Herr 2010 reflex walker: a planar, muscle-driven biped (``docs/walker.md``).

- :mod:`~myotendon.walker.model` -- the body, the Geyer <-> MuJoCo angle map, 14 muscles on
  lever paths, soft limits, falls, the start state;
- :mod:`~myotendon.walker.build` -- a run put together (ground, limits, pushes, reflexes);
- :mod:`~myotendon.walker.run` -- :func:`walk`, one call from gains to gait metrics;
- :mod:`~myotendon.walker.gait` -- the result, gait events, metrics and tables;
- :mod:`~myotendon.walker.figures` -- gait figures and the stick-figure animation;
- :mod:`~myotendon.walker.cli` -- the ``myotendon walk`` command.
"""

from __future__ import annotations

from myotendon.walker.model import WalkerModel
from myotendon.walker.run import walk

__all__ = ["WalkerModel", "walk"]
