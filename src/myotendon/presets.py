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

Nothing else is accepted, so that a typing error is never silently ignored: an unknown table or
key (``[shapes]``, ``fmax``) is an error listing the allowed names and the nearest one, a
number given as a string (``f_max = "4000"``) is an error naming the file, the muscle and the
key, and a file that is not UTF-8 text is an error naming the file. A value that is legal but
outside the range of any real muscle (:data:`~myotendon.params.PHYSICAL_RANGES`, e.g.
``l_opt = 10``) gives a :class:`~myotendon.errors.PhysicalRangeWarning` naming the file.

>>> from myotendon.presets import geyer_herr_2010
>>> m = geyer_herr_2010()
>>> m.names
('SOL', 'TA', 'GAS', 'VAS', 'HAM', 'GLU', 'HFL')
>>> m["VAS"].f_max, m["SOL"].v_max
(6000.0, 6.0)
"""

from __future__ import annotations

import difflib
import os
import tomllib
import warnings
from collections.abc import Iterable, Mapping
from importlib import resources
from pathlib import Path
from typing import Any

from myotendon.errors import ParameterError, PhysicalRangeWarning, warn_physical
from myotendon.params import PARAM_NAMES, MuscleParams, MuscleSet

_FIELDS = set(PARAM_NAMES) | {"name"}
_TOP_KEYS = ("muscle", "shape")
"""The top-level tables of a muscle file: ``[shape]`` and ``[[muscle]]``."""


def check_keys(where: str, what: str, keys: Iterable[str], allowed: Iterable[str]) -> None:
    """Raise if ``keys`` has a name not in ``allowed``, listing the allowed names and the
    nearest match of each unknown one.

    >>> check_keys("m.toml", "top-level key(s)", ["shapes", "muscle"], _TOP_KEYS)
    Traceback (most recent call last):
        ...
    myotendon.errors.ParameterError: m.toml has unknown top-level key(s) ['shapes']; allowed: ['muscle', 'shape'] (did you mean 'shape' for 'shapes'?)
    """
    known = sorted(allowed)
    unknown = sorted(set(keys) - set(known))
    if not unknown:
        return
    hints = []
    for key in unknown:
        near = difflib.get_close_matches(str(key), known, n=1, cutoff=0.5)
        if near:
            hints.append(f"{near[0]!r} for {key!r}")
    hint = f" (did you mean {', '.join(hints)}?)" if hints else ""
    raise ParameterError(f"{where} has unknown {what} {unknown}; allowed: {known}{hint}")


def check_numbers(where: str, values: Mapping[str, Any]) -> None:
    """Raise if a parameter of ``values`` (a key of :data:`~myotendon.params.PARAM_NAMES`) is
    not a TOML number: ``f_max = "4000"`` is text, and is refused rather than converted."""
    for key, value in values.items():
        if key in PARAM_NAMES and (isinstance(value, bool) or not isinstance(value, (int, float))):
            kind = "a string" if isinstance(value, str) else f"a {type(value).__name__}"
            fix = "; write the number without quotes" if isinstance(value, str) else ""
            raise ParameterError(f"{where}: {key} must be a number, got {value!r} ({kind}{fix})")


def make_muscle(source: str, values: Mapping[str, Any]) -> MuscleParams:
    """``MuscleParams(**values)``, with ``source`` (the file) in front of its
    :class:`~myotendon.errors.PhysicalRangeWarning` messages."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PhysicalRangeWarning)
        m = MuscleParams(**values)
    for w in caught:
        if issubclass(w.category, PhysicalRangeWarning):
            warn_physical(f"{source}: {w.message}")
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return m


def muscles_from_dict(doc: dict[str, Any], source: str = "<dict>") -> MuscleSet:
    """Build a :class:`MuscleSet` from a parsed muscle document (see the module docstring)."""
    check_keys(source, "top-level key(s)", doc, _TOP_KEYS)
    shape = doc.get("shape", {})
    if not isinstance(shape, dict):
        raise ParameterError(f"{source}: [shape] must be a table, got {shape!r}")
    check_keys(f"{source}: [shape]", "field(s)", shape, PARAM_NAMES)
    check_numbers(f"{source}: [shape]", shape)
    entries = doc.get("muscle")
    if not isinstance(entries, list) or not entries:
        raise ParameterError(f"{source}: needs at least one [[muscle]] table")
    muscles = []
    for i, entry in enumerate(entries):
        if not isinstance(entry, dict):
            raise ParameterError(f"{source}: muscle #{i + 1} must be a table, got {entry!r}")
        check_keys(f"{source}: muscle #{i + 1}", "field(s)", entry, _FIELDS)
        name = entry.get("name")
        check_numbers(f"{source}: muscle {name!r}" if isinstance(name, str) else f"{source}: muscle #{i + 1}",
                      entry)
        values = {**shape, **entry}
        missing = [k for k in ("name", "f_max", "l_opt", "l_slack", "v_max") if k not in values]
        if missing:
            raise ParameterError(f"{source}: muscle #{i + 1} is missing {missing}")
        try:
            muscles.append(make_muscle(source, values))
        except ParameterError as e:
            raise ParameterError(f"{source}: {e}") from None
    try:
        return MuscleSet(muscles)
    except ParameterError as e:
        raise ParameterError(f"{source}: {e}") from None


def read_toml(path: str | os.PathLike[str], kind: str = "muscle file") -> dict[str, Any]:
    """Parse a TOML file; unreadable, non-UTF-8 or malformed files raise naming the file (and
    the line)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")  # a byte-order mark, as some editors write, is fine
    except OSError as e:
        raise ParameterError(f"cannot read {kind} {str(p)!r}: {e.strerror}") from None
    except UnicodeDecodeError as e:
        raise ParameterError(f"{p}: not a UTF-8 text file ({kind}): {e.reason} at byte "
                             f"{e.start}; save it as UTF-8") from None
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
