"""Bring your own model: MuJoCo models with ``<muscle>`` actuators, and OpenSim ``.osim`` files.

- :func:`convert` / :func:`load` (``muscles="convert"``): every MuJoCo muscle actuator of a
  model becomes one of our compliant Geyer muscles on the same tendon
  (:mod:`~myotendon.interop.mjmuscles`, docs/interop.md §1);
- :func:`~myotendon.interop.fidelity.conversion_fidelity`: force of each converted muscle at
  full activation and passive, beside MuJoCo's, across its length range (docs/interop.md §2);
- :mod:`~myotendon.interop.osim`: an OpenSim model read and evaluated with OpenSim's own
  Python package, written as an MJCF file and a muscle table (docs/interop.md §3).

>>> import warnings
>>> import myotendon.interop as mi
>>> with warnings.catch_warnings(record=True):  # one muscle uses a fallback
...     model = mi.load(mi.mujoco_example(), muscles="convert")
>>> model.names, model.conversion.passive
(('BIC', 'TRI', 'BRA', 'ANC'), {'ligament': 'no actuator (stiffness 5)'})
"""

from __future__ import annotations

import os
import warnings
from typing import Any

import mujoco

from myotendon.errors import ConversionWarning
from myotendon.interop.mjmuscles import (
    Conversion,
    ConvertedMuscle,
    convert,
    is_muscle,
    mujoco_example,
    table_toml,
)
from myotendon.mujoco.model import MusculoskeletalModel, load_spec
from myotendon.mujoco.model import load as _load

__all__ = ["Conversion", "ConvertedMuscle", "convert", "is_muscle", "load", "mujoco_example",
           "table_toml"]


def load(model: str | os.PathLike[str] | mujoco.MjSpec, muscles: Any = "convert", *,
         existing: str = "refuse") -> MusculoskeletalModel:
    """:func:`myotendon.mujoco.load`, and with ``muscles="convert"`` (the default) the model's
    MuJoCo muscles converted by :func:`convert` instead of a table.

    The returned model's ``conversion`` is the :class:`Conversion` (``None`` for a table).
    Muscles that used a fallback or were clipped are named in one
    :class:`~myotendon.errors.ConversionWarning`; ``model.conversion.report()`` says why.
    """
    if not (isinstance(muscles, str) and muscles == "convert"):
        out = _load(model, muscles, existing=existing)
        out.conversion = None
        return out
    conv = convert(model, existing=existing)
    out = load_spec(conv.spec.copy(), conv.table(), conv.source)
    out.conversion = conv
    flagged = [c.name for c in conv.muscles if c.fallback or c.clipped]
    if flagged:
        warnings.warn(f"{conv.source}: {len(flagged)} of {len(conv.muscles)} converted muscles "
                      f"used a fallback or were clipped: {', '.join(flagged)} (see "
                      f"model.conversion.report())", ConversionWarning, stacklevel=2)
    return out
