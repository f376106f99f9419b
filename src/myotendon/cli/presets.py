"""``myotendon presets``: the preset muscles and their parameters."""

from __future__ import annotations

from pathlib import Path

from myotendon.cli.options import (
    check_out,
    muscle_option,
    out_options,
    print_table,
    resolve_muscles,
    writing,
    written,
)
from myotendon.cli.policy import command

__all__ = ["presets"]

FILES = ("presets.csv", "presets.json", "presets.png", "presets_summary.json")
"""What the command writes into --out."""


@command()
@muscle_option(help="Muscles to list (default: the Geyer-Herr 2010 presets).")
@out_options
def presets(muscle_spec: str | None, out: Path, overwrite: bool) -> None:
    """The preset muscles and their parameters, as a table.

    Writes presets.csv (one row per muscle, SI units; its units in presets.json),
    presets.png (bars of F_max, lengths, v_max) and presets_summary.json (values, units and
    allowed ranges).

    \b
    Example:
      myotendon presets --out results/presets
    """
    from myotendon.params import PARAM_UNITS
    from myotendon.viz.report import write_presets

    ms = resolve_muscles(muscle_spec)
    check_out(out, FILES, overwrite)
    with writing(out):
        paths = write_presets(ms, out)
    keys = ["f_max", "l_opt", "l_slack", "v_max", "w", "n", "k", "eps_ref", "tau"]
    print_table(["muscle"] + [f"{k} [{PARAM_UNITS[k]}]" for k in keys],
                [[m.name] + [getattr(m, k) for k in keys] for m in ms])
    written(paths, out)
