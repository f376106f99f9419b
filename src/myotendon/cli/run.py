"""``myotendon run``: simulate an MJCF model with muscles and write its results.

The command is a thin shell over :meth:`myotendon.mujoco.MusculoskeletalModel.simulate`; the
package's CLI group registers it (``main.add_command(run, "run")``), so it belongs to the
``cli`` layer (DESIGN "Layers") and reads its excitation file with the reader ``myotendon
simulate`` uses, :func:`myotendon.io.read_signal_csv` (one rule for both commands). Heavy imports
(MuJoCo, Numba, Matplotlib) happen inside the command, so ``--help`` stays fast.
"""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import click

__all__ = ["run"]

_EXAMPLE = """
\b
Example:
  myotendon run arm.xml --muscles arm.toml --excitation 0.2 --duration 2 --out runs/arm
  myotendon run arm.xml --muscles arm.toml --key rest --duration 1 --gif --out runs/rest
  myotendon run arm.xml --muscles arm.toml --excitation u.csv --duration 3 --out runs/csv

\b
EXCITATION is a number in [0, 1] applied to every muscle, or a CSV file read as by
'myotendon simulate': a 'time' column [s] and one column per muscle (named as in the
table; other columns are ignored), values in [0, 1] interpolated linearly to the step
times; its time column must cover 0 .. duration (one row: held throughout).

\b
Writes into DIR: joints.csv, muscles.csv, moment_arms.csv (each with its metadata in a
.json file of the same name), the same as OpenSim .sto files,
joint_angles.png, muscle_forces.png, fibre_lengths.png, moment_arms.png and summary.json
(the resolved settings and a digest of the run); --gif adds animation.gif.
"""


def _excitation_value(text: str) -> float | Path:
    try:
        value = float(text)
    except ValueError:
        path = Path(text)
        if path.suffix.lower() != ".csv":
            raise click.BadParameter(f"must be a number in [0, 1] or a .csv file, got {text!r}",
                                     param_hint="--excitation") from None
        if not path.is_file():
            raise click.BadParameter(f"file {text!r} does not exist",
                                     param_hint="--excitation") from None
        return path
    if not (math.isfinite(value) and 0.0 <= value <= 1.0):
        raise click.BadParameter(f"must be in [0, 1], got {text}", param_hint="--excitation")
    return value


@click.command("run", epilog=_EXAMPLE)
@click.argument("model", type=click.Path(exists=True, dir_okay=False, path_type=Path),
                metavar="MODEL.xml")
@click.option("--muscles", "table", required=True, metavar="TABLE.toml",
              type=click.Path(exists=True, dir_okay=False, path_type=Path),
              help="Muscle table: which tendon each muscle pulls on, and its parameters.")
@click.option("--excitation", default="0.05", show_default=True, metavar="VALUE|FILE.csv",
              help="Excitation of every muscle, or a CSV file of excitations over time.")
@click.option("--duration", type=click.FloatRange(min=0.0, min_open=True), default=1.0,
              show_default=True, help="Simulated time [s].")
@click.option("--dt", type=click.FloatRange(min=0.0, min_open=True), default=None,
              help="Time step [s] (default: the model's timestep).")
@click.option("--method", type=click.Choice(["implicit", "bdf2", "euler", "rk4"]),
              default="implicit",
              show_default=True, help="Muscle integrator (docs/model.md §4).")
@click.option("--every", type=click.IntRange(min=1), default=1, show_default=True,
              help="Record every N-th step.")
@click.option("--key", default=None, metavar="NAME",
              help="Start from this keyframe of the model (default: its qpos0, at rest).")
@click.option("--gif/--no-gif", default=False, show_default=True,
              help="Also write animation.gif (planar models look best).")
@click.option("--out", "out_dir", required=True, metavar="DIR",
              type=click.Path(file_okay=False, path_type=Path), help="Output directory.")
@click.option("--overwrite", is_flag=True, help="Write into DIR even if it is not empty.")
def run(model: Path, table: Path, excitation: str, duration: float, dt: float | None,
        method: str, every: int, key: str | None, gif: bool, out_dir: Path,
        overwrite: bool) -> None:
    """Simulate MODEL.xml with the muscles of TABLE.toml coupled to MuJoCo.

    Every muscle starts in static equilibrium at the initial pose (the model's qpos0, or
    --key); the muscles and the skeleton are stepped together, the muscle tension applied
    along each tendon.
    """
    exc = _excitation_value(excitation)
    if out_dir.exists() and any(out_dir.iterdir()) and not overwrite:
        raise click.BadParameter(f"{str(out_dir)!r} is not empty (pass --overwrite)",
                                 param_hint="--out")

    import numpy as np

    from myotendon.errors import MyotendonError, SimulationFailedWarning
    from myotendon.io import read_signal_csv
    from myotendon.mujoco.model import load
    from myotendon.mujoco.plots import save_figures
    from myotendon.mujoco.result import check_column_names
    from myotendon.simulate import n_steps_for

    try:
        mm = load(model, muscles=table)
        check_column_names(mm.joint_names, mm.dof_names, mm.names, str(model))
        step = float(mm.mj_model.opt.timestep) if dt is None else dt
        n_steps = n_steps_for(duration, step)
        u = exc if isinstance(exc, float) else read_signal_csv(
            exc, mm.names, np.arange(n_steps + 1) * step, quantity="excitation", low=0.0,
            high=1.0)
        with warnings.catch_warnings():  # a failed run is reported below, as an error
            warnings.simplefilter("ignore", SimulationFailedWarning)
            result = mm.simulate(duration, u, dt=step, method=method, every=every, key=key,
                                 progress=n_steps > 20000)
    except MyotendonError as e:  # a bad file or parameter: exit 1
        raise click.ClickException(str(e)) from None
    if not result.success:  # diverged: nothing is written, and the message says what to change
        raise click.ClickException(f"the run failed, no files written: {result.message}")

    out_dir.mkdir(parents=True, exist_ok=True)
    files = [p.name for p in result.to_csv(out_dir)] + [p.name for p in result.to_sto(out_dir)]
    files += [name for name, _ in save_figures(result, out_dir)]
    if gif:
        from myotendon.mujoco.animate import animate

        animate(mm, result, out_dir / "animation.gif")
        files.append("animation.gif")
    summary = result.summary()
    summary["settings"] = {"model": str(model), "muscles": str(table),
                           "excitation": excitation, "duration": duration, "dt": step,
                           "method": method, "every": every, "key": key}
    summary["files"] = files + ["summary.json"]
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2, default=str) + "\n",
                                          encoding="utf-8")
    _print_table(result, summary)
    click.echo(f"wrote {len(files) + 1} files to {out_dir}")


def _print_table(result, summary: dict) -> None:
    meta = result.meta
    click.echo(f"{Path(meta['model']).name}: {meta['n_steps']} steps of {meta['dt']:g} s "
               f"({meta['method']}, {meta['integrator']}), wall {meta['wall_time_s']:.2f} s")
    click.echo(f"{'joint':<14}{'min':>10}{'max':>10}{'final':>10}")
    for name, j in summary["joints"].items():
        slide = name in meta.get("slide_joints", ())
        f = (lambda x: f"{x:10.4f}") if slide else (lambda x: f"{math.degrees(x):10.1f}")
        unit = "m" if slide else "deg"
        click.echo(f"{name + ' [' + unit + ']':<14}{f(j['min'])}{f(j['max'])}{f(j['final'])}")
    click.echo(f"{'muscle':<14}{'F_SE max [N]':>14}{'mean a':>9}{'l_ce/l_opt':>16}")
    for name, mus in summary["muscles"].items():
        lo, hi = mus.get("l_ce_norm_range", [float("nan"), float("nan")])
        click.echo(f"{name:<14}{mus['f_se_max_N']:14.1f}{mus['a_mean']:9.3f}"
                   f"{lo:8.2f}-{hi:<7.2f}")
