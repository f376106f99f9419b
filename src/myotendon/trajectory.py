"""Simulation results as labelled arrays, and their CSV and OpenSim ``.sto`` files (DESIGN §6).

A :class:`Trajectory` holds the recorded times ``t`` (shape ``(n_rec,)``) and, per field, an
array of shape ``(n_rec, n_muscles)`` in SI units. Saving is a function of the result, never a
side effect of simulating; files are written to a temporary name and renamed, so a failed write
leaves nothing half-written. The CSV is a plain table (header, then rows); its metadata goes to
the JSON file beside it (``run.csv`` -> ``run.json``, see :mod:`myotendon.files`).

>>> import numpy as np, tempfile, os
>>> tr = Trajectory(t=np.array([0.0, 0.1]), names=("VAS",),
...                 data={"a": np.array([[0.01], [0.5]])}, meta={"method": "implicit"})
>>> path = os.path.join(tempfile.mkdtemp(), "run.csv")
>>> tr.to_csv(path)
>>> back = Trajectory.from_csv(path)
>>> bool(np.array_equal(back.a, tr.a)), back.names, back.meta["method"]
(True, ('VAS',), 'implicit')
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from myotendon.errors import ParameterError
from myotendon.files import (  # noqa: F401 (atomic_write: public here too)
    atomic_write,
    read_sidecar,
    write_csv,
    write_sto,
)

FIELDS: tuple[str, ...] = ("u", "a", "l_mtu", "l_ce", "v_ce", "f_ce", "f_pe", "f_be", "f_se")
"""Every field a simulation can record, in file order."""

UNITS: dict[str, str] = {
    "u": "1", "a": "1", "l_mtu": "m", "l_ce": "m", "v_ce": "m/s",
    "f_ce": "N", "f_pe": "N", "f_be": "N", "f_se": "N",
}
DESCRIPTIONS: dict[str, str] = {
    "u": "excitation", "a": "activation", "l_mtu": "muscle-tendon length",
    "l_ce": "fibre length", "v_ce": "fibre velocity (lengthening positive)",
    "f_ce": "contractile force", "f_pe": "parallel-elastic force", "f_be": "buffer force",
    "f_se": "tendon force (= muscle force)",
}

# OpenSim names: states as /forceset/<muscle>/<state>, outputs as /forceset/<muscle>|<output>.
_STO_LABELS = {
    "u": "|excitation", "a": "/activation", "l_mtu": "|length", "l_ce": "/fiber_length",
    "v_ce": "|fiber_velocity", "f_ce": "|active_fiber_force", "f_pe": "|passive_fiber_force",
    "f_be": "|buffer_force", "f_se": "|tendon_force",
}



def _parse_labels(p: Path, line: int, labels: list[str]) -> tuple[list[str], dict[str, dict[str, int]]]:
    """Muscle names in first-seen order and, per field, muscle -> column index."""
    names: list[str] = []
    columns: dict[str, dict[str, int]] = {}
    for j, label in enumerate(labels[1:], start=1):
        f, _, m = label.partition(":")
        if f not in FIELDS or not m:
            raise ParameterError(f"{p}: line {line}: column {j + 1} {label!r} is not <field>:<muscle>")
        if m in columns.setdefault(f, {}):
            raise ParameterError(f"{p}: line {line}: column {j + 1} {label!r} appears twice")
        columns[f][m] = j
        if m not in names:
            names.append(m)
    return names, columns


def _parse_rows(p: Path, first_line: int, rows: list[str], n_cols: int) -> NDArray[np.float64]:
    table = np.empty((len(rows), n_cols))
    for r, text in enumerate(rows):
        cells = text.split(",")
        if len(cells) != n_cols:
            raise ParameterError(
                f"{p}: line {first_line + r}: expected {n_cols} columns, got {len(cells)}"
            )
        for j, cell in enumerate(cells):
            try:
                table[r, j] = float(cell)
            except ValueError:
                raise ParameterError(
                    f"{p}: line {first_line + r}: column {j + 1}: {cell!r} is not a number"
                ) from None
    return table


@dataclass(frozen=True)
class Trajectory:
    """Recorded states and forces of a set of muscles over time.

    Attributes: ``t`` [s], shape ``(n_rec,)``; ``names`` of the muscles; ``data``, field ->
    array ``(n_rec, n_muscles)`` (fields of :data:`FIELDS`, units in :data:`UNITS`), also
    reachable as attributes (``traj.f_se``); ``meta``, how it was made (method, dt, ...);
    ``energy``, what a meter integrated during the run (``simulate(..., meter=...)``), or None.
    """

    t: NDArray[np.float64]
    names: tuple[str, ...]
    data: dict[str, NDArray[np.float64]]
    meta: dict[str, Any] = field(default_factory=dict)
    energy: Any = None

    def __post_init__(self) -> None:
        n_rec, n = len(self.t), len(self.names)
        for name, arr in self.data.items():
            if name not in FIELDS:
                raise ParameterError(f"trajectory field must be one of {list(FIELDS)}, got {name!r}")
            if arr.shape != (n_rec, n):
                raise ParameterError(f"field {name!r} must have shape {(n_rec, n)}, got {arr.shape}")

    def __getattr__(self, name: str) -> NDArray[np.float64]:
        data = object.__getattribute__(self, "data")
        if name in data:
            return data[name]
        if name in FIELDS:
            raise AttributeError(f"field {name!r} was not recorded; recorded: {list(data)}")
        raise AttributeError(name)

    @property
    def fields(self) -> tuple[str, ...]:
        """Recorded fields, in file order."""
        return tuple(f for f in FIELDS if f in self.data)

    def muscle(self, name: str) -> dict[str, NDArray[np.float64]]:
        """One muscle's recorded fields as 1-D arrays."""
        if name not in self.names:
            from myotendon.params import unknown_muscle_message

            raise KeyError(unknown_muscle_message(name, self.names))
        j = self.names.index(name)
        return {f: self.data[f][:, j] for f in self.fields}

    # --- CSV --------------------------------------------------------------------------------

    def _columns(self, label: Callable[[str, str], str]) -> tuple[list[str], NDArray[np.float64]]:
        """``time`` and every recorded field per muscle, labelled ``label(field, muscle)``."""
        labels = ["time"]
        cols = [self.t[:, None]]
        for f in self.fields:
            labels += [label(f, m) for m in self.names]
            cols.append(self.data[f])
        return labels, np.hstack(cols)

    def to_csv(self, path: str | os.PathLike[str]) -> None:
        """Write a CSV: a header ``time,<field>:<muscle>,...`` and one row per recorded time,
        numbers in the shortest form that reads back exactly, so :meth:`from_csv` gets back the
        very values written. :attr:`meta` and the unit of each field go to the JSON file beside
        it (``run.csv`` -> ``run.json``, :func:`myotendon.files.sidecar_path`)."""
        labels, table = self._columns(lambda f, m: f"{f}:{m}")
        write_csv(path, labels, table, meta={**self.meta, "units": {f: UNITS[f] for f in self.fields}})

    @classmethod
    def from_csv(cls, path: str | os.PathLike[str]) -> "Trajectory":
        """Read a CSV written by :meth:`to_csv`; columns are matched to muscles by name, and
        :attr:`meta` is read from the JSON file beside it when there is one (else ``{}``).
        Lines starting with ``#`` before the header are skipped.

        Errors name the file, the line (1-based, as an editor shows it) and the column.
        """
        p = Path(path)
        try:
            lines = p.read_text(encoding="utf-8").splitlines()
        except OSError as e:
            raise ParameterError(f"cannot read trajectory {str(p)!r}: {e.strerror}") from None
        except UnicodeDecodeError as e:
            raise ParameterError(f"{p}: not a text (UTF-8) file: {e.reason}") from None
        meta = read_sidecar(p) or {}
        meta.pop("units", None)
        first = 1
        while first <= len(lines) and lines[first - 1].startswith("#"):
            first += 1
        body = lines[first - 1:]
        if not body or not body[0].startswith("time"):
            raise ParameterError(f"{p}: line {first}: expected a header starting with 'time'")
        labels = body[0].split(",")
        names, columns = _parse_labels(p, first, labels)
        table = _parse_rows(p, first + 1, body[1:], len(labels))
        data: dict[str, NDArray[np.float64]] = {}
        for field_name, by_muscle in columns.items():
            missing = [m for m in names if m not in by_muscle]
            if missing:
                raise ParameterError(f"{p}: line {first}: field {field_name!r} has no column for muscle(s) {missing}")
            data[field_name] = np.ascontiguousarray(table[:, [by_muscle[m] for m in names]])
        return cls(t=np.ascontiguousarray(table[:, 0]), names=tuple(names), data=data, meta=meta)

    # --- OpenSim storage ------------------------------------------------------------------

    def to_sto(self, path: str | os.PathLike[str]) -> None:
        """Write an OpenSim storage file (``.sto``, tab separated, ``endheader``).

        Muscle states use OpenSim's state paths (``/forceset/VAS/activation``,
        ``/forceset/VAS/fiber_length``), other quantities its output paths
        (``/forceset/VAS|tendon_force``). Values in SI units.
        """
        labels, table = self._columns(lambda f, m: f"/forceset/{m}{_STO_LABELS[f]}")
        write_sto(path, labels, table, name="myotendon")
