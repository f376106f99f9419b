"""Muscle presets and TOML muscle files.

A muscle file is TOML with an optional ``[shape]`` table of shared constants and one
``[[muscle]]`` table per muscle (``name``, ``f_max``, ``l_opt``, ``l_slack``, ``v_max`` and any
other :class:`~myotendon.params.MuscleParams` field, which overrides ``[shape]``)::

    [shape]
    tau = 0.01

    [[muscle]]
    name = "VAS"
    f_max = 6000.0   # N
    l_opt = 0.08     # m
    l_slack = 0.23   # m
    v_max = 12.0     # l_opt/s

>>> from myotendon.presets import geyer_herr_2010
>>> m = geyer_herr_2010()
>>> m.names
('SOL', 'TA', 'GAS', 'VAS', 'HAM', 'GLU', 'HFL')
>>> m["VAS"].f_max, m["SOL"].v_max
(6000.0, 6.0)
"""

from __future__ import annotations

import os
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from myotendon.errors import ParameterError
from myotendon.params import PARAM_NAMES, MuscleParams, MuscleSet

_FIELDS = set(PARAM_NAMES) | {"name"}


def muscles_from_dict(doc: dict[str, Any], source: str = "<dict>") -> MuscleSet:
    """Build a :class:`MuscleSet` from a parsed muscle document (see the module docstring)."""
    shape = doc.get("shape", {})
    if not isinstance(shape, dict):
        raise ParameterError(f"{source}: [shape] must be a table, got {shape!r}")
    bad_shape = sorted(set(shape) - set(PARAM_NAMES))
    if bad_shape:
        raise ParameterError(f"{source}: [shape] has unknown field(s) {bad_shape}; allowed: {list(PARAM_NAMES)}")
    entries = doc.get("muscle")
    if not isinstance(entries, list) or not entries:
        raise ParameterError(f"{source}: needs at least one [[muscle]] table")
    muscles = []
    for i, entry in enumerate(entries):
        if not isinstance(entry, dict):
            raise ParameterError(f"{source}: muscle #{i + 1} must be a table, got {entry!r}")
        unknown = sorted(set(entry) - _FIELDS)
        if unknown:
            raise ParameterError(
                f"{source}: muscle #{i + 1} has unknown field(s) {unknown}; allowed: {sorted(_FIELDS)}"
            )
        values = {**shape, **entry}
        missing = [k for k in ("name", "f_max", "l_opt", "l_slack", "v_max") if k not in values]
        if missing:
            raise ParameterError(f"{source}: muscle #{i + 1} is missing {missing}")
        try:
            muscles.append(MuscleParams(**values))
        except ParameterError as e:
            raise ParameterError(f"{source}: {e}") from None
    try:
        return MuscleSet(muscles)
    except ParameterError as e:
        raise ParameterError(f"{source}: {e}") from None


def read_toml(path: str | os.PathLike[str], kind: str = "muscle file") -> dict[str, Any]:
    """Parse a TOML file; unreadable or malformed files raise naming the file (and the line)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise ParameterError(f"cannot read {kind} {str(p)!r}: {e.strerror}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ParameterError(f"{p}: not valid TOML: {e}") from None


def load_muscles(path: str | os.PathLike[str]) -> MuscleSet:
    """Load a TOML muscle file (see the module docstring); errors name the file."""
    return muscles_from_dict(read_toml(path), str(path))


def geyer_herr_2010() -> MuscleSet:
    """The seven leg muscles of Geyer & Herr 2010 (docs/model.md §7), from ``data/geyer_herr_2010.toml``."""
    text = resources.files("myotendon.data").joinpath("geyer_herr_2010.toml").read_text("utf-8")
    return muscles_from_dict(tomllib.loads(text), "geyer_herr_2010.toml")


PRESETS = {"geyer_herr_2010": geyer_herr_2010}
"""Preset muscle sets by name."""
