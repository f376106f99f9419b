"""``myotendon run``: a MuJoCo model with muscles, simulated, and its results written.

A thin shell over :meth:`myotendon.mujoco.MusculoskeletalModel.simulate`; the excitation file is
read by the reader of ``myotendon simulate`` (one rule for both commands), and the results are
written by :func:`myotendon.viz.report.write_run`, as the arm of ``myotendon demo`` is.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import click

from myotendon.cli.options import check_out, out_options, seconds, steps_note, writing, written
from myotendon.cli.policy import command
from myotendon.cli.simulate import DT_MAX

__all__ = ["FILES", "run"]

FILES = ("joints.*", "muscles.*", "moment_arms.*", "joint_angles.png", "muscle_forces.png",
         "fibre_lengths.png", "animation.gif", "summary.json")
"""What the command writes into --out (globs)."""

BUILTIN_NAMES = ("planar_arm", "hanging_mass")
"""Models that ship with the package, named by MODEL without a file."""

_EXAMPLE = """
\b
Examples:
  myotendon run planar_arm --excitation 0.2 --duration 2 --gif --out results/planar_arm
  myotendon run planar_arm --excitation 0.2 --duration 2 --video arm.mp4 --out results/arm
  myotendon run hanging_mass --excitation u.csv --duration 1 --out results/mass
  myotendon run arm.xml --muscles arm.toml --key rest --duration 1 --out results/mine

\b
MODEL is a built-in model (planar_arm, hanging_mass; their muscle tables come with them)
or an MJCF file, whose muscle table --muscles names.

\b
EXCITATION is a number in [0, 1] applied to every muscle, or a CSV file read as by
'myotendon simulate': a 'time' column [s] and one column per muscle (named as in the
table; other columns are ignored), values in [0, 1] interpolated linearly to the step
times; its time column must cover 0 .. duration (one row: held throughout).

\b
Writes into DIR: joints.csv, muscles.csv, moment_arms.csv (each with its metadata in a
.json file of the same name), the same as OpenSim .sto files,
joint_angles.png, muscle_forces.png, fibre_lengths.png, moment_arms.png and summary.json
(the settings, the status and a digest of the run, with units); --gif adds animation.gif
(2-D, Matplotlib), --video NAME.mp4 or NAME.gif a video rendered by MuJoCo (3-D, muscles
coloured by activation, --video-speed 0.25 shows it four times slower; MP4 needs
pip install 'myotendon[video]'). Where no OpenGL back end works (a display, EGL, OSMesa),
the video falls back to the 2-D animation and the command says which library is missing.
A run that diverges writes nothing and exits with 1, saying when and what to change.
"""


def _model_files(model: str, table: str | None) -> tuple[Path, Path, str]:
    """(MJCF file, muscle table, how to name the model) from MODEL and --muscles."""
    from myotendon.mujoco.model import builtin_paths

    if model in BUILTIN_NAMES and not Path(model).exists():
        xml, builtin_table = builtin_paths(model)
        return xml, Path(table) if table else builtin_table, f"{model} (built in)"
    path = Path(model)
    if not path.is_file():
        near = [n for n in BUILTIN_NAMES if n.casefold() == model.casefold()]
        hint = f" (did you mean the built-in model {near[0]!r}?)" if near else ""
        raise click.BadParameter(f"{model!r} is neither a built-in model ({', '.join(BUILTIN_NAMES)}) "
                                 f"nor an existing file{hint}", param_hint="'MODEL'")
    if table is None:
        raise click.BadParameter("an MJCF file needs its muscle table: --muscles TABLE.toml",
                                 param_hint="'--muscles'")
    return path, Path(table), str(path)


def _excitation(text: str) -> float | str:
    """A number in [0, 1], or the name of an existing .csv file."""
    try:
        value = float(text)
    except ValueError:
        if Path(text).suffix.lower() != ".csv":
            raise click.BadParameter(f"must be a number in [0, 1] or a .csv file, got {text!r}",
                                     param_hint="'--excitation'") from None
        if not Path(text).is_file():
            raise click.BadParameter(f"file {text!r} does not exist", param_hint="'--excitation'") from None
        return text
    if not (math.isfinite(value) and 0.0 <= value <= 1.0):
        raise click.BadParameter(f"must be in [0, 1], got {text}", param_hint="'--excitation'")
    return value


@command("run", epilog=_EXAMPLE)
@click.argument("model", metavar="MODEL")
@click.option("--muscle", "--muscles", "table", metavar="TABLE.toml",
              help="Muscle table: which tendon each muscle pulls on, and its parameters "
                   "(default for a built-in model: its own).")
@click.option("--excitation", default="0.05", show_default=True, metavar="VALUE|FILE.csv",
              help="Excitation of every muscle, or a CSV file of excitations over time.")
@click.option("--duration", type=seconds(0.0, 3600.0), default=1.0, show_default=True,
              help="Simulated time [s], in (0, 3600]; rounded up to whole steps of --dt.")
@click.option("--dt", type=seconds(0.0, DT_MAX), default=None,
              help=f"Time step [s], in (0, {DT_MAX:g}] (default: the model's timestep).")
@click.option("--method", type=click.Choice(["implicit", "bdf2", "euler", "rk4"]), default="implicit",
              show_default=True, help="Muscle integrator (docs/model.md §4).")
@click.option("--every", type=click.IntRange(min=1), default=1, show_default=True,
              help="Record every k-th step.")
@click.option("--key", default=None, metavar="NAME",
              help="Start from this keyframe of the model (default: its qpos0, at rest).")
@click.option("--gif/--no-gif", default=False, show_default=True,
              help="Also write animation.gif (planar models look best).")
@click.option("--video", metavar="NAME.mp4|NAME.gif", default=None,
              help="Also write a video rendered by MuJoCo into DIR (MP4 or GIF).")
@click.option("--video-speed", type=click.FloatRange(min=0.001, max=10.0), default=1.0,
              show_default=True, help="Simulated seconds per second of video (0.25: 4x slower).")
@click.option("--video-fps", type=click.FloatRange(min=1.0, max=120.0), default=30.0,
              show_default=True, help="Frames per second of the video.")
@out_options
def run(model: str, table: str | None, excitation: str, duration: float, dt: float | None, method: str,
        every: int, key: str | None, gif: bool, video: str | None, video_speed: float,
        video_fps: float, out: Path, overwrite: bool) -> None:
    """Simulate MODEL with its muscles coupled to MuJoCo.

    Every muscle starts in static equilibrium at the initial pose (the model's qpos0, or
    --key); the muscles and the skeleton are stepped together, the muscle tension applied
    along each tendon.
    """
    xml, table_path, model_name = _model_files(model, table)
    if not table_path.is_file():
        raise click.BadParameter(f"muscle table {str(table_path)!r} does not exist", param_hint="'--muscles'")
    exc = _excitation(excitation)
    video_name = check_video(video, taken=("animation.gif",) if gif else ())
    check_out(out, FILES + ((video_name, Path(video_name).with_suffix(".gif").name) if video_name else ()),
              overwrite)

    import numpy as np

    from myotendon.errors import SimulationFailedWarning
    from myotendon.io import read_signal_csv
    from myotendon.mujoco.model import load
    from myotendon.mujoco.result import check_column_names
    from myotendon.simulate import n_steps_for

    mm = load(xml, muscles=table_path)
    check_column_names(mm.joint_names, mm.dof_names, mm.names, str(xml))
    step = float(mm.mj_model.opt.timestep) if dt is None else dt
    if not 0.0 < step <= DT_MAX:
        raise click.BadParameter(f"the model's timestep {step:g} s is outside (0, {DT_MAX:g}] s; pass --dt",
                                 param_hint="'--dt'")
    n_steps = n_steps_for(duration, step)
    u = exc if isinstance(exc, float) else read_signal_csv(
        exc, mm.names, np.arange(n_steps + 1) * step, quantity="excitation", low=0.0, high=1.0)
    _warn_explicit_at_low_activation(method, u)
    with warnings.catch_warnings():  # a failed run is reported below, as an error
        warnings.simplefilter("ignore", SimulationFailedWarning)
        result = mm.simulate(duration, u, dt=step, method=method, every=every, key=key,
                             progress=n_steps > 20000)
    if not result.success:  # diverged: nothing is written, and the message says what to change
        raise click.ClickException(f"the run failed, no files written: {result.message}")

    note = steps_note(duration, step, n_steps)
    settings = {"model": model_name, "muscles": str(table_path), "excitation": excitation,
                "duration_requested": duration, "dt": step, "method": method, "every": every,
                "key": key, "steps_note": note}
    from myotendon.viz.report import write_run

    with writing(out):
        paths = write_run(mm, result, out, settings=settings, gif=gif, progress=True,
                          video=video_name, video_options={"speed": video_speed, "fps": video_fps})
    if note:
        click.echo(note)
    _print_summary(result)
    written(paths, out)


def check_video(video: str | None, taken: tuple[str, ...] = ()) -> str | None:
    """``--video``: a file name (no folder) ending in .mp4 or .gif, whose encoder is here, and
    none of the names in ``taken`` (the command's other files)."""
    if video is None:
        return None
    from myotendon.viz.render import FORMATS, video_encoder_missing

    hint = "'--video'"
    if Path(video).name != video or Path(video).suffix.lower() not in FORMATS:
        raise click.BadParameter(f"must be a file name ending in .mp4 or .gif (written into --out), "
                                 f"got {video!r}", param_hint=hint)
    if video in taken:
        raise click.BadParameter(f"{video!r} is the name of another file the command writes; "
                                 "choose another name", param_hint="'--video'")
    missing = video_encoder_missing(video)
    if missing:
        raise click.BadParameter(missing, param_hint=hint)
    return video


def _warn_explicit_at_low_activation(method: str, u) -> None:
    """The warning of :func:`myotendon.simulate.simulate`, for a coupled run: an explicit method
    meets a = 0's singular force-velocity relation where the excitation is below
    :data:`~myotendon.simulate.EXPLICIT_A_MIN` (the muscles start at a = u(0))."""
    import numpy as np

    from myotendon.mtu import EXPLICIT_A_MIN

    low = float(np.min(u))
    if method in ("euler", "rk4") and low < EXPLICIT_A_MIN:
        warnings.warn(f"method {method!r} with excitation {low!r} < {EXPLICIT_A_MIN:g}: the explicit "
                      "force-velocity relation is singular at a = 0 and the fibre may overshoot; use "
                      "--method implicit (exact at a = 0)", RuntimeWarning, stacklevel=2)


def _print_summary(result) -> None:
    meta = result.meta
    summary = result.summary()
    click.echo(f"{Path(meta['model']).name}: {meta['n_steps']} steps of {meta['dt']:g} s to t = "
               f"{result.t_end:.6g} s ({meta['method']}, {meta['integrator']}), wall "
               f"{meta['wall_time_s']:.2f} s")
    click.echo(f"{'joint':<14}{'min':>10}{'max':>10}{'final':>10}")
    for name, j in summary["joints"].items():
        slide = name in meta.get("slide_joints", ())
        f = (lambda x: f"{x:10.4f}") if slide else (lambda x: f"{math.degrees(x):10.1f}")
        unit = "m" if slide else "deg"
        click.echo(f"{name + ' [' + unit + ']':<14}{f(j['min'])}{f(j['max'])}{f(j['final'])}")
    click.echo(f"{'muscle':<14}{'F_SE max [N]':>14}{'mean a':>9}{'l_ce/l_opt':>16}")
    for name, mus in summary["muscles"].items():
        lo, hi = mus.get("l_ce_norm_range", [float("nan"), float("nan")])
        click.echo(f"{name:<14}{mus['f_se_max_N']:14.1f}{mus['a_mean']:9.3f}{lo:8.2f}-{hi:<7.2f}")
