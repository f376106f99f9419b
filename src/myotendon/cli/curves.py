"""``myotendon curves``: the element curves of a muscle, plotted."""

from __future__ import annotations

from pathlib import Path

from myotendon.cli.options import (
    FORMULATION,
    check_out,
    muscle_option,
    out_options,
    print_table,
    resolve_muscles,
    writing,
    written,
)
from myotendon.cli.policy import command

__all__ = ["curves"]


def files(names) -> list[str]:
    """What the command writes into --out for the muscles ``names``."""
    return [f"curves_{n}{s}" for n in names for s in (".csv", ".json", ".png", "_summary.json")]


@command()
@muscle_option(default="VAS", help="Muscle(s) to plot, from the presets or a TOML file.")
@FORMULATION
@out_options
def curves(muscle_spec: str, formulation: str, out: Path, overwrite: bool) -> None:
    """The element curves of a muscle, plotted.

    For each muscle: curves_NAME.png (f_L, f_PE, f_BE; f_V; f_SE; the static MTU force against
    MTU length at four activations), curves_NAME.csv (the sampled curves; units in
    curves_NAME.json) and curves_NAME_summary.json (key points).

    \b
    Example:
      myotendon curves --muscle SOL --out results/curves
    """
    from myotendon.viz.report import curve_key_points, write_curves

    ms = resolve_muscles(muscle_spec)
    check_out(out, files(ms.names), overwrite)
    paths, rows = [], []
    with writing(out):
        for m in ms:
            paths += write_curves(m, out, formulation)[0]
            rows.append([m.name] + list(curve_key_points(m).values()))
    print_table(["muscle", *curve_key_points(ms[0])], rows)
    written(paths, out)
