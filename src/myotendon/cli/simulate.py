"""``myotendon simulate``: muscles under prescribed MTU length and excitation."""

from __future__ import annotations

from pathlib import Path

import click

from myotendon.cli.options import (
    FORMULATION,
    PROGRESS_SECONDS,
    check_out,
    is_file,
    muscle_option,
    out_options,
    print_table,
    resolve_muscles,
    seconds,
    steps_note,
    values,
    writing,
    written,
)
from myotendon.cli.policy import command

__all__ = ["FILES", "signal", "simulate"]

FILES = ("simulate.csv", "simulate.json", "simulate.sto", "simulate.png", "simulate_summary.json")
"""What the command writes into --out."""

DT_MAX = 0.01
"""Largest time step [s] of ``simulate`` and ``run``."""

_NS_PER_MUSCLE_STEP = 300e-9
"""Rough cost of one implicit muscle-step [s], for deciding on a progress bar."""


def signal(spec: str | None, names, t, *, option: str, quantity: str, low: float, high: float,
           low_open: bool, unit: str, default):
    """A ``VALUE|FILE.csv`` option: one number, one per muscle (commas), or a CSV file read by
    :func:`myotendon.io.read_signal_csv` onto the times ``t`` (the one rule of ``simulate`` and
    ``run``); ``None`` gives ``default``."""
    import numpy as np

    from myotendon.io import read_signal_csv

    if spec is None:
        return default
    spec = spec.strip()
    if is_file(spec):
        if not Path(spec).is_file():
            raise click.BadParameter(f"file {spec!r} does not exist", param_hint=option)
        return read_signal_csv(spec, names, t, quantity=quantity, low=low, high=high, low_open=low_open,
                               unit=unit)
    got = values(spec, len(names), names, option=option, quantity=quantity, low=low, high=high,
                 low_open=low_open, unit=unit)
    return np.broadcast_to(np.array(got), (len(names),)).copy()


@command()
@muscle_option(default="VAS", help="Muscles to simulate: preset names or a TOML muscle file.",
               metavar="NAME,NAME|FILE.toml")
@click.option("--l-mtu", "l_mtu_spec", metavar="VALUE|FILE.csv",
              help="MTU length [m]: one value, one per muscle (comma-separated), or a CSV with a time "
                   "column and one column per muscle. Default: each muscle's l_opt + l_slack.")
@click.option("--excitation", "u_spec", metavar="VALUE|FILE.csv", default="1", show_default=True,
              help="Excitation in [0, 1]: value(s) or a CSV like --l-mtu.")
@click.option("--activation", "a0_spec", metavar="VALUE",
              help="Initial activation in [0, 1], one value or one per muscle; the muscles start in "
                   "static equilibrium at it. Default: the excitation at t = 0.")
@click.option("--duration", type=seconds(0.0, 3600.0), default=0.5, show_default=True,
              help="Simulated time [s], in (0, 3600]; rounded up to whole steps of --dt.")
@click.option("--dt", type=seconds(0.0, DT_MAX), default=1e-3, show_default=True,
              help=f"Time step [s], in (0, {DT_MAX:g}].")
@click.option("--method", type=click.Choice(["implicit", "bdf2", "euler", "rk4", "reference"]),
              default="implicit", show_default=True, help="Integration method (docs/model.md §4).")
@click.option("--every", type=click.IntRange(1), default=1, show_default=True,
              help="Record every k-th step (and the last one always).")
@FORMULATION
@out_options
def simulate(muscle_spec: str, l_mtu_spec: str | None, u_spec: str, a0_spec: str | None, duration: float,
             dt: float, method: str, every: int, formulation: str, out: Path, overwrite: bool) -> None:
    """A free simulation under prescribed MTU length and excitation.

    The muscles start in static equilibrium at the initial activation (--activation, default
    the excitation at t = 0). Writes simulate.csv (the trajectory: every field per muscle, SI
    units; its metadata and units in simulate.json), simulate.sto (OpenSim storage),
    simulate.png and simulate_summary.json, and prints final and peak values.

    CSV inputs have a header 'time,<muscle>,...' and are interpolated linearly onto the steps;
    their time column must cover the run. A duration that is not a whole number of steps is
    rounded up to the next step (the output says so).

    \b
    Examples:
      myotendon simulate --muscle VAS,SOL --activation 0.01 --excitation 1 --duration 0.3
      myotendon simulate --muscle VAS --l-mtu 0.32 --activation 1 --excitation 0 --duration 0.2
      myotendon simulate --muscle VAS --l-mtu lengths.csv --excitation u.csv --dt 0.0005
    """
    import numpy as np

    from myotendon.simulate import check_memory, n_steps_for
    from myotendon.simulate import simulate as run
    from myotendon.trajectory import FIELDS

    ms = resolve_muscles(muscle_spec, "'--muscle'")
    n_steps = n_steps_for(duration, dt)
    # memory, before anything is allocated: the records, and each CSV input interpolated onto
    # the step times (twice: read, then copied by simulate) with its time column
    n_csv = sum(is_file(spec) for spec in (l_mtu_spec, u_spec))
    check_memory(n_steps, len(ms), len(FIELDS), every, every_name="--every", record_name=None,
                 extra=8 * (n_steps + 1) * (1 + 2 * n_csv * len(ms)) if n_csv else 0,
                 extra_what=f"{n_csv} CSV input(s) at the {n_steps + 1} step times")
    t = np.arange(n_steps + 1) * dt if n_csv else None
    l_mtu = signal(l_mtu_spec, ms.names, t, option="'--l-mtu'", quantity="l_mtu", low=0.0, high=10.0,
                   low_open=True, unit="m", default=ms.l_opt + ms.l_slack)
    u = signal(u_spec, ms.names, t, option="'--excitation'", quantity="excitation", low=0.0, high=1.0,
               low_open=False, unit="", default=1.0)
    if a0_spec is not None and is_file(a0_spec):
        raise click.BadParameter("takes a value (one, or one per muscle), not a file", param_hint="'--activation'")
    a0 = signal(a0_spec, ms.names, None, option="'--activation'", quantity="activation", low=0.0,
                high=1.0, low_open=False, unit="", default=None)
    check_out(out, FILES, overwrite)
    note = steps_note(duration, dt, n_steps)
    show = n_steps * len(ms) * _NS_PER_MUSCLE_STEP > PROGRESS_SECONDS and method != "reference"
    tr = run(ms, duration, dt, l_mtu, u, method=method, formulation=formulation, a0=a0, every=every,
             progress=show)
    from myotendon.viz.report import write_simulation

    settings = {"muscles": list(ms.names), "l_mtu": l_mtu_spec, "excitation": u_spec,
                "activation": a0_spec, "duration_requested": duration, "t_end": float(tr.t[-1]),
                "steps_note": note, "f_max": ms.f_max.tolist()}
    with writing(out):
        paths, per = write_simulation(tr, out, settings)
    if note:
        click.echo(note)
    keys = ["final_a", "final_l_ce_m", "final_force_N", "peak_force_N", "peak_force_norm"]
    print_table(["muscle"] + keys, [[m] + [per[m][k] for k in keys] for m in ms.names])
    written(paths, out)
