"""The result type of every experiment: named tables with units and a summary."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from myotendon.errors import ParameterError
from myotendon.files import write_table_csv
from myotendon.params import MuscleSet


COLUMNS: dict[str, tuple[str, str]] = {
    "muscle": ("", "muscle name"),
    "time": ("s", "time since the protocol's event (release, ramp start, excitation onset)"),
    "u": ("1", "excitation"),
    "a": ("1", "activation"),
    "l_mtu": ("m", "muscle-tendon length"),
    "l_ce": ("m", "fibre length"),
    "l_ce_norm": ("1", "fibre length / l_opt"),
    "v_ce": ("m/s", "fibre velocity, lengthening positive"),
    "v_norm": ("1", "fibre velocity / (v_max l_opt), lengthening positive"),
    "speed_norm": ("1", "MTU ramp speed / (v_max l_opt), lengthening positive"),
    "load": ("N", "clamped tendon force"),
    "load_norm": ("1", "clamped tendon force / F_max"),
    "force": ("N", "tendon force (= muscle force)"),
    "force_norm": ("1", "tendon force / F_max"),
    "force_active": ("N", "contractile-element force F_CE"),
    "force_passive": ("N", "parallel-elastic force F_PE"),
    "force_analytic": ("N", "the model's relation at the measured state (see the module docstring)"),
    "error_norm": ("1", "(measured - analytic) / F_max"),
    "settle_time": ("s", "time after which the force changed slower than tol F_max/s"),
}
"""Every column an experiment table may hold: name -> (unit, description)."""


# --- the result object ----------------------------------------------------------------------


@dataclass(frozen=True)
class ExperimentResult:
    """What an experiment measured.

    Attributes
    ----------
    name : str
        The protocol (``"isometric"``, ...).
    muscles : tuple of str
        The muscles, in order.
    tables : dict
        Table name -> column name -> 1-D array; all columns of a table have one length (one row
        per point or sample) and are named in :data:`COLUMNS` (units there, SI).
    summary : dict
        Measured figures, the analytic values they are compared with, and per-muscle values
        under ``"per_muscle"`` (muscle -> flat dict of numbers). JSON-ready (NaN -> None).
    meta : dict
        The protocol's settings.
    params : MuscleSet or None
        The parameters of the muscles (for plots of the analytic curves).
    """

    name: str
    muscles: tuple[str, ...]
    tables: dict[str, dict[str, NDArray[Any]]]
    summary: dict[str, Any]
    meta: dict[str, Any] = field(default_factory=dict)
    params: MuscleSet | None = None

    def __post_init__(self) -> None:
        for tname, cols in self.tables.items():
            lengths = {len(c) for c in cols.values()}
            if len(lengths) > 1:
                raise ParameterError(f"table {tname!r} columns must have one length, got {sorted(lengths)}")
            unknown = [c for c in cols if c not in COLUMNS]
            if unknown:
                raise ParameterError(f"table {tname!r} has columns not in COLUMNS: {unknown}")

    def select(self, table: str, **where: object) -> dict[str, NDArray[Any]]:
        """Rows of a table whose columns equal the given values (floats compared to 1e-9).

        >>> r = ExperimentResult("x", ("A",), {"t": {"muscle": np.array(["A", "B"]),
        ...                                         "a": np.array([0.5, 1.0])}}, {})
        >>> r.select("t", muscle="B")["a"].tolist()
        [1.0]
        """
        cols = self.tables[table]
        mask = np.ones(len(next(iter(cols.values()))), dtype=bool)
        for key, value in where.items():
            col = cols[key]
            if col.dtype.kind in "US":
                mask &= col == value
            else:
                mask &= np.abs(col - float(value)) <= 1e-9 * max(1.0, abs(float(value)))
        return {k: v[mask] for k, v in cols.items()}

    def units(self, table: str) -> dict[str, str]:
        """Unit of each column of a table."""
        return {c: COLUMNS[c][0] for c in self.tables[table]}

    def to_csv(self, directory: str | Path, stem: str | None = None) -> list[Path]:
        """Write each table as ``<stem>_<table>.csv`` in ``directory``, its title and units in
        ``<stem>_<table>.json`` beside it (see :func:`myotendon.files.write_table_csv`);
        returns the paths, each CSV followed by its JSON file."""
        stem = self.name if stem is None else stem
        paths: list[Path] = []
        for tname, cols in self.tables.items():
            path = Path(directory) / f"{stem}_{tname}.csv"
            paths += write_table_csv(path, cols, self.units(tname), title=f"{self.name} {tname}")
        return paths
