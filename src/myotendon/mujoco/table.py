"""Muscle tables: which MuJoCo tendon each muscle pulls on, and its Hill parameters (TOML).

A muscle table is a TOML file with one ``[[muscle]]`` table per muscle. Each names the spatial
(or fixed) ``tendon`` of the MJCF file that is the muscle's path, and gives its parameters
either from a preset plus overrides or in full::

    # optional: constants shared by every muscle below (any MuscleParams field)
    [shape]
    v_max = 10.0

    [[muscle]]
    tendon = "biceps_long"              # the tendon in the MJCF file
    name = "BIClong"                    # optional; defaults to the tendon's name
    preset = "geyer_herr_2010:GAS"      # optional: start from a preset muscle ...
    f_max = 624.3                       # ... and override any field (SI units)

    [[muscle]]
    tendon = "brachialis"               # without a preset, f_max, l_opt, l_slack, v_max
    f_max = 987.3                       # are required
    l_opt = 0.086
    l_slack = 0.054
    v_max = 10.0

Precedence per field: the preset's value, then ``[shape]``, then the muscle's own entry. A
top-level ``ignore_tendons = ["ligament"]`` lists tendons of the model that are not muscles;
every other tendon of the model must have a muscle (see :func:`match_tendons`). Parameters are
validated by :class:`myotendon.params.MuscleParams`, and every error names the file and the
muscle. As in a muscle file (:mod:`myotendon.presets`), an unknown table or key is an error
listing the allowed names and the nearest one, and so is a number given as a string.

>>> from myotendon.mujoco.table import table_from_dict
>>> t = table_from_dict({"muscle": [{"tendon": "t1", "preset": "geyer_herr_2010:VAS",
...                                  "f_max": 500.0}]})
>>> t.tendons, t.muscles.names, t.muscles["t1"].f_max, t.muscles["t1"].l_opt
(('t1',), ('t1',), 500.0, 0.08)
"""

from __future__ import annotations

import difflib
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from myotendon.errors import ParameterError
from myotendon.params import PARAM_NAMES, MuscleParams, MuscleSet
from myotendon.presets import PRESETS, check_keys, check_numbers, make_muscle, read_toml

__all__ = ["MuscleTable", "load_table", "match_tendons", "table_from_dict"]

_ENTRY_KEYS = {"tendon", "name", "preset"} | set(PARAM_NAMES)
_TOP_KEYS = {"muscle", "shape", "ignore_tendons", "model", "source"}


@dataclass(frozen=True)
class MuscleTable:
    """A parsed muscle table: ``muscles`` (a :class:`~myotendon.params.MuscleSet`, in table
    order), the ``tendons`` they pull on (same order), the ``ignore_tendons`` and the ``source``
    it came from (a file name, for messages)."""

    muscles: MuscleSet
    tendons: tuple[str, ...]
    ignore_tendons: tuple[str, ...]
    source: str


def _near(name: str, known: Sequence[str]) -> str:
    near = difflib.get_close_matches(name, list(known), n=1, cutoff=0.5)
    return f" (did you mean {near[0]!r}?)" if near else ""


def _preset_params(spec: object, where: str) -> dict[str, Any]:
    if not isinstance(spec, str) or ":" not in spec:
        raise ParameterError(f"{where}: preset must be 'set:muscle' (e.g. "
                             f"'geyer_herr_2010:GAS'), got {spec!r}")
    set_name, _, muscle = spec.partition(":")
    if set_name not in PRESETS:
        raise ParameterError(f"{where}: unknown preset set {set_name!r}; known: "
                             f"{', '.join(sorted(PRESETS))}{_near(set_name, sorted(PRESETS))}")
    muscles = PRESETS[set_name]()
    if muscle not in muscles:
        raise ParameterError(f"{where}: preset set {set_name!r} has no muscle {muscle!r}; "
                             f"known: {', '.join(muscles.names)}{_near(muscle, muscles.names)}")
    values = muscles[muscle].as_dict(derived=False)
    values.pop("name")
    return values


def table_from_dict(doc: dict[str, Any], source: str = "<dict>") -> MuscleTable:
    """Build a :class:`MuscleTable` from a parsed TOML document (see the module docstring)."""
    check_keys(source, "top-level key(s)", doc, _TOP_KEYS)
    shape = doc.get("shape", {})
    if not isinstance(shape, dict):
        raise ParameterError(f"{source}: [shape] must be a table, got {shape!r}")
    check_keys(f"{source}: [shape]", "field(s)", shape, PARAM_NAMES)
    check_numbers(f"{source}: [shape]", shape)
    ignore = doc.get("ignore_tendons", [])
    if not isinstance(ignore, list) or not all(isinstance(x, str) for x in ignore):
        raise ParameterError(f"{source}: ignore_tendons must be a list of tendon names, "
                             f"got {ignore!r}")
    entries = doc.get("muscle")
    if not isinstance(entries, list) or not entries:
        raise ParameterError(f"{source}: needs at least one [[muscle]] table")

    muscles: list[MuscleParams] = []
    tendons: list[str] = []
    for k, entry in enumerate(entries, start=1):
        if not isinstance(entry, dict):
            raise ParameterError(f"{source}: muscle #{k} must be a table, got {entry!r}")
        tendon = entry.get("tendon")
        label = f"muscle #{k}" + (f" (tendon {tendon!r})" if isinstance(tendon, str) else "")
        where = f"{source}: {label}"
        if not isinstance(tendon, str) or not tendon:
            raise ParameterError(f"{where}: tendon must be the name of a tendon of the model, "
                                 f"got {tendon!r}")
        check_keys(where, "field(s)", entry, _ENTRY_KEYS)
        check_numbers(where, entry)
        if tendon in tendons:
            raise ParameterError(f"{where}: tendon {tendon!r} already has a muscle "
                                 f"(muscle #{tendons.index(tendon) + 1}); one muscle per tendon")
        if tendon in ignore:
            raise ParameterError(f"{where}: tendon {tendon!r} is also in ignore_tendons")
        values: dict[str, Any] = {}
        if "preset" in entry:
            values.update(_preset_params(entry["preset"], where))
        values.update(shape)
        values.update({key: v for key, v in entry.items() if key in PARAM_NAMES})
        missing = [key for key in ("f_max", "l_opt", "l_slack", "v_max") if key not in values]
        if missing:
            raise ParameterError(f"{where}: is missing {missing} (give them, or a preset)")
        name = entry.get("name", tendon)
        try:
            muscles.append(make_muscle(source, {"name": name, **values}))
        except ParameterError as e:
            raise ParameterError(f"{where}: {e}") from None
        tendons.append(tendon)
    try:
        muscle_set = MuscleSet(muscles)
    except ParameterError as e:
        raise ParameterError(f"{source}: {e}") from None
    return MuscleTable(muscle_set, tuple(tendons), tuple(ignore), source)


def load_table(path: str | os.PathLike[str]) -> MuscleTable:
    """Read a muscle table from a TOML file; errors name the file."""
    return table_from_dict(read_toml(path, "muscle table"), str(path))


def match_tendons(table: MuscleTable, model_tendons: Sequence[str], model_source: str) -> None:
    """Check that the table and the model name the same tendons, else raise naming the first
    that is missing on one side.

    Every muscle's tendon must exist in the model; every tendon of the model must have a
    muscle or be listed in ``ignore_tendons``.

    >>> from myotendon.mujoco.table import table_from_dict, match_tendons
    >>> t = table_from_dict({"muscle": [{"tendon": "bicpes", "preset": "geyer_herr_2010:GAS"}]})
    >>> match_tendons(t, ["biceps"], "arm.xml")
    Traceback (most recent call last):
        ...
    myotendon.errors.ParameterError: <dict>: muscle 'bicpes' pulls on tendon 'bicpes', which arm.xml does not have; its tendons: biceps (did you mean 'biceps'?)
    """
    known = list(model_tendons)
    for name, tendon in zip(table.muscles.names, table.tendons):
        if tendon not in known:
            listed = ", ".join(known) if known else "(none)"
            raise ParameterError(
                f"{table.source}: muscle {name!r} pulls on tendon {tendon!r}, which "
                f"{model_source} does not have; its tendons: {listed}{_near(tendon, known)}")
    for tendon in table.ignore_tendons:
        if tendon not in known:
            raise ParameterError(f"{table.source}: ignore_tendons names tendon {tendon!r}, which "
                                 f"{model_source} does not have{_near(tendon, known)}")
    for tendon in known:
        if tendon not in table.tendons and tendon not in table.ignore_tendons:
            raise ParameterError(
                f"{model_source}: tendon {tendon!r} has no muscle in {table.source} (add a "
                f"[[muscle]] with tendon = {tendon!r}, or list it in ignore_tendons)")
