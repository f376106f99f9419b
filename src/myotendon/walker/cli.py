"""``myotendon walk``: the GH2010 reflex walker from the command line.

A thin shell over :func:`myotendon.walker.walk`, registered in the package's CLI group; heavy
imports happen inside the command, so ``--help`` stays fast.
"""

from __future__ import annotations

from pathlib import Path

import click

__all__ = ["walk"]

_EXAMPLE = """
\b
Examples:
  myotendon walk --duration 20 --out runs/walk
  myotendon walk --gains paper --duration 300 --no-gif --out runs/paper
  myotendon walk --gains my_gains.toml --push 200,5,0.1 --out runs/push

\b
GAINS is a shipped set (2006: H. Geyer's control script; paper: the published values) or a
TOML gain file: a [gains] table, optionally with  base = "2006"  to change only some gains.
A fall ends the walk (exit status 0, the condition is reported); writes into DIR:
walk.csv (+ walk.json, units and settings), walk.sto, metrics.json, gait_grf.png,
gait_angles.png, gait_activations.png, gait_metabolic.png and walk.gif. The gross metabolic
cost of transport is metered in the loop (--energy, Wang 2012 by default); --video walk.mp4
(or .gif) adds a video rendered by MuJoCo, the camera following the walker (the 2-D GIF where
no OpenGL back end works).
"""


def _push(text: str) -> tuple[float, float, float]:
    parts = text.split(",")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != 3:
        raise click.BadParameter(f"must be FORCE,START,DURATION (N, s, s), got {text!r}",
                                 param_hint="--push")
    return values  # type: ignore[return-value]


@click.command("walk", epilog=_EXAMPLE)
@click.option("--gains", default="2006", show_default=True,
              help="Reflex gains: 2006, paper, or a TOML gain file.")
@click.option("--ground", type=click.Choice(["geyer", "mujoco"]), default="geyer",
              show_default=True,
              help="Ground model: 'geyer' (Geyer's ground as applied forces) or 'mujoco' "
                   "(MuJoCo's own contact: 5 mm spheres at heel and ball on a plane, per point "
                   "Geyer's stiffness M g / 1 cm and damping 6540 N s/m, friction 0.9, "
                   "elliptic cone; docs/walker.md section 5).")
@click.option("--duration", type=float, default=10.0, show_default=True,
              help="Simulated time [s] (the walk stops earlier if it falls).")
@click.option("--dt", type=float, default=0.001, show_default=True,
              help="Step [s]; must divide the 5, 10 and 20 ms reflex delays.")
@click.option("--speed", type=float, default=1.3, show_default=True,
              help="Initial forward speed [m/s].")
@click.option("--push", "pushes", multiple=True, metavar="F,T,D",
              help="Push the trunk with F newtons (+ forward) from T s for D s; repeatable.")
@click.option("--record-every", type=float, default=None,
              help="Record interval [s]; default 1 ms up to 60 s, else 5 ms.")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Output folder (nothing is written without it).")
@click.option("--figures/--no-figures", default=True, show_default=True,
              help="Write the gait figures.")
@click.option("--gif/--no-gif", default=True, show_default=True,
              help="Write the stick-figure animation.")
@click.option("--energy", type=click.Choice(["wang2012", "bhargava2004", "umberger2010", "none"]),
              default="wang2012", show_default=True,
              help="Metabolic model metered in the loop (none: no cost of transport).")
@click.option("--loop", type=click.Choice(["compiled", "python"]), default="compiled",
              show_default=True, help="Time loop (python: the slow reference).")
@click.option("--video", metavar="NAME.mp4|NAME.gif", default=None,
              help="Also write a video rendered by MuJoCo into the --out folder.")
def walk(gains, ground, duration, dt, speed, pushes, record_every, out, figures, gif, energy,
         loop, video):
    """Walk the Geyer & Herr 2010 reflex biped and report its gait."""
    from myotendon.errors import MyotendonError
    from myotendon.walker.run import describe
    from myotendon.walker.run import walk as run_walk

    parsed = [_push(p) for p in pushes]
    if video is not None:
        from myotendon.cli.run import check_video

        video = check_video(video, taken=("walk.gif",) if figures and gif else ())
        if out is None:
            raise click.BadParameter("needs --out (the folder the video is written into)",
                                     param_hint="'--video'")
    try:
        res = run_walk(duration, gains=gains, ground=ground, dt=dt, speed=speed,
                       pushes=parsed, record_every=record_every, loop=loop,
                       progress=duration >= 30, out=out, figures=figures, animation=gif,
                       energy=None if energy == "none" else energy)
    except MyotendonError as e:
        raise click.ClickException(str(e)) from None
    click.echo(describe(res))
    if video is not None:
        from myotendon.viz.render import render

        rendered = render(res, out / video, progress=True)
        click.echo(f"video: {rendered.path.name} ({rendered.frames} frames, {rendered.backend})")
    if out is not None:
        click.echo(f"wrote {out}/")
    if res.status < 0:
        raise click.ClickException(f"the walk failed: {res.message}")
