"""The Geyer & Herr 2010 reflex walker: a planar, muscle-driven biped (``docs/walker.md``).

- :mod:`~myotendon.walker.model` -- the body, the Geyer <-> MuJoCo angle map, 14 muscles on
  lever paths, soft limits, falls, the start state;
"""

from __future__ import annotations

from myotendon.walker.model import WalkerModel

__all__ = ["WalkerModel"]
