"""``myotendon view``: MuJoCo's interactive viewer, the model driven by our muscles.

The run steps in this process (:class:`~myotendon.mujoco.simulator.Simulator`, in real time)
while MuJoCo's passive viewer (``mujoco.viewer.launch_passive``) shows a copy of the body: each
frame the pose is copied over and the tendons are coloured by activation. The excitation is a
constant, a CSV file (as ``myotendon run`` reads it, held after its last row), or the viewer's
own sliders: the copy has one zero-force actuator ``excite_<muscle>`` per muscle, whose control
(0 to 1, the Control panel on the right) is read as that muscle's excitation.
"""

from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path

import click

from myotendon.cli.policy import command

__all__ = ["view", "display_missing"]

_EXAMPLE = """
\b
Examples:
  myotendon view planar_arm                       # excitations from the viewer's sliders
  myotendon view planar_arm --excitation 0.2
  myotendon view arm.xml --muscles arm.toml --excitation u.csv --key rest

\b
MODEL and --muscles as for 'myotendon run'. EXCITATION is 'sliders' (the Control panel of the
viewer, one slider excite_<muscle> per muscle, 0 to 1), a number in [0, 1] for every muscle,
or a CSV file of excitations over time (held after its last row). Close the window to stop.
Needs a display; without one, render a video: myotendon run MODEL --video out.mp4.
"""


def display_missing(environ=None) -> str:
    """Why no window can be opened here ("" when one may): on Linux, neither ``DISPLAY`` nor
    ``WAYLAND_DISPLAY`` is set.

    >>> display_missing({})[:30]
    'no display: DISPLAY and WAYLAN'
    >>> display_missing({"DISPLAY": ":0"})
    ''
    """
    env = os.environ if environ is None else environ
    if sys.platform.startswith("linux") and not (env.get("DISPLAY") or env.get("WAYLAND_DISPLAY")):
        return ("no display: DISPLAY and WAYLAND_DISPLAY are unset, so the viewer has no window to "
                "open; render a video instead: myotendon run MODEL --video out.mp4")
    return ""


def _view_model(mm, width: int = 1280, height: int = 960):
    """The copy the viewer shows: the model's file with a sky and light, and one zero-force
    actuator ``excite_<muscle>`` (control 0-1) per muscle, whose slider is its excitation."""
    import mujoco

    from myotendon.viz.render import _decorate

    spec = mujoco.MjSpec.from_file(str(mm.source))
    for name, tendon in zip(mm.names, mm.tendons):
        act = spec.add_actuator()
        act.name, act.target = f"excite_{name}", tendon
        act.trntype = mujoco.mjtTrn.mjTRN_TENDON
        act.gainprm = [0.0] * 10  # no force: the slider only carries a number
        act.biasprm = [0.0] * 10
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.ctrlrange = [0.0, 1.0]
    for t in spec.tendons:
        t.width = max(float(t.width), 0.006)
    return _decorate(spec, floor=False, width=width, height=height)


@command("view", epilog=_EXAMPLE)
@click.argument("model", metavar="MODEL")
@click.option("--muscle", "--muscles", "table", metavar="TABLE.toml",
              help="Muscle table (default for a built-in model: its own).")
@click.option("--excitation", default="sliders", show_default=True,
              metavar="sliders|VALUE|FILE.csv", help="Where the excitations come from.")
@click.option("--key", default=None, metavar="NAME", help="Start from this keyframe of the model.")
@click.option("--method", type=click.Choice(["implicit", "bdf2", "euler", "rk4"]),
              default="implicit", show_default=True, help="Muscle integrator.")
def view(model: str, table: str | None, excitation: str, key: str | None, method: str) -> None:
    """Open MuJoCo's interactive viewer on MODEL, its muscles driving it in real time."""
    from myotendon.cli.run import _excitation, _model_files

    xml, table_path, _ = _model_files(model, table)
    if not table_path.is_file():
        raise click.BadParameter(f"muscle table {str(table_path)!r} does not exist",
                                 param_hint="'--muscles'")
    exc = "sliders" if excitation.strip().lower() == "sliders" else _excitation(excitation)
    missing = display_missing()
    if missing:
        raise click.ClickException(missing)

    import mujoco
    import mujoco.viewer
    import numpy as np

    from myotendon.io import read_signal_csv
    from myotendon.mujoco.model import load
    from myotendon.viz.render import _rgba

    mm = load(xml, muscles=table_path)
    sim = mm.simulator(method=method)
    u_of_t = None
    if isinstance(exc, str) and exc != "sliders":  # sampled once on the steps of the file's span
        from myotendon.files import read_table_csv

        t_last = float(np.max(read_table_csv(exc)[0].get("time", np.zeros(1))))
        grid = np.arange(0.0, max(t_last, 0.0) + sim.dt / 2, sim.dt)
        rows = read_signal_csv(exc, mm.names, grid, quantity="excitation", low=0.0, high=1.0)
        u_of_t = lambda t: rows[min(int(round(t / sim.dt)), len(rows) - 1)]  # noqa: E731
    u0 = 0.02 if exc == "sliders" else (exc if isinstance(exc, float) else u_of_t(0.0))
    sim.reset(u0, key=key)
    vm = _view_model(mm)
    vd = mujoco.MjData(vm)
    excite = np.array([mujoco.mj_name2id(vm, mujoco.mjtObj.mjOBJ_ACTUATOR, f"excite_{n}")
                       for n in mm.names])
    tendons = np.array([mujoco.mj_name2id(vm, mujoco.mjtObj.mjOBJ_TENDON, t) for t in mm.tendons])
    vd.ctrl[excite] = np.broadcast_to(np.asarray(u0, dtype=float), (mm.n_muscles,))
    try:
        viewer = mujoco.viewer.launch_passive(vm, vd)
    except Exception as e:  # GLFW could not open a window after all
        raise click.ClickException(f"the viewer could not open a window: {e}") from None
    start = time.perf_counter()
    with viewer:
        while viewer.is_running():
            if exc == "sliders":
                sim.excitation = np.clip(vd.ctrl[excite], 0.0, 1.0)
            elif u_of_t is not None:
                sim.excitation = u_of_t(sim.time)
            behind = (time.perf_counter() - start) - sim.time
            n = max(1, min(int(behind / sim.dt), int(0.05 / sim.dt)))  # real time, 50 ms at most
            if sim.step(n) < 0:
                raise click.ClickException(f"the run failed: {sim.message()}")
            with viewer.lock():
                vd.qpos[:] = sim.d.qpos
                vd.time = sim.time
                mujoco.mj_fwdPosition(vm, vd)
                vm.tendon_rgba[tendons] = _rgba(np.asarray(sim.state.a), 1.0)
            viewer.sync()
            slack = sim.time - (time.perf_counter() - start)
            if slack > 0:
                time.sleep(min(slack, 0.02))
            if not math.isfinite(sim.time):
                break
