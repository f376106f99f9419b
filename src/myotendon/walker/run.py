"""``walk()``: the GH2010 reflex walker in one call, with its gait metrics, tables and figures.

>>> from myotendon.walker import walk
>>> res = walk(duration=0.2, gains="2006")
>>> res.status_name, round(res.t_end, 3), res.angles.shape[1:]
('success', 0.2, (2, 3))
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from myotendon.checks import positive
from myotendon.energy import model_name
from myotendon.errors import ParameterError
from myotendon.mujoco.simulator import status_fields
from myotendon.mujoco.stages import C_CLAMPED
from myotendon.simulate import n_steps_for
from myotendon.mtu import forces_array
from myotendon.walker.build import OUT_ADR, Push, walker_simulator
from myotendon.walker.gait import HUMAN_COT, WalkResult, from_record
from myotendon.walker.model import WalkerModel

__all__ = ["walk"]


def walk(duration: float = 10.0, *, gains: Any = "2006", ground: str = "geyer",
         dt: float = 0.001, speed: float = 1.3, pushes: Sequence[Push] = (),
         record_every: float | None = None, loop: str = "compiled", progress: bool = False,
         out: str | os.PathLike[str] | None = None, figures: bool = True,
         animation: bool = True, energy: Any = "wang2012") -> WalkResult:
    """Walk the GH2010 biped from Geyer's start for ``duration`` seconds or until it falls.

    Parameters
    ----------
    duration : float
        Simulated time [s].
    gains : str, path or dict
        Reflex gains: ``"2006"`` (H. Geyer's control script, default), ``"paper"``, a TOML gain
        file or a dict (:func:`myotendon.control.gh2010.load_gains`).
    ground : str
        ``"geyer"``: Geyer's ground as applied forces (the default); ``"mujoco"``: MuJoCo's own
        contact, spheres at the contact points on a plane, with the settings of
        :data:`~myotendon.walker.model.MUJOCO_CONTACT` (``docs/walker.md`` §5).
    dt : float
        Step [s] of MuJoCo and the muscles; it must divide the 5, 10 and 20 ms delays.
    speed : float
        Initial forward speed [m/s] of every body.
    pushes : sequence of (force [N], start [s], duration [s])
        Horizontal pushes on the trunk's centre of mass (positive: forward).
    record_every : float, optional
        Record interval [s] (a whole number of steps); default 1 ms up to 60 s, 5 ms beyond.
    loop : str
        ``"compiled"`` or ``"python"`` (the reference loop; the same walk).
    out : path, optional
        Folder for ``walk.csv``, ``walk.sto``, ``metrics.json`` and, with ``figures``, the
        gait figures and (with ``animation``) ``walk.gif``.
    energy : str, energy model kind or None
        The metabolic model metered in the loop (``"wang2012"``, the default,
        ``"bhargava2004"``, ``"umberger2010"`` or a kind of :mod:`myotendon.energy`); ``None``
        meters nothing (no cost of transport).

    Returns
    -------
    WalkResult
        With ``metrics`` (walking speed, step length, cadence, stance and double-support
        fractions, distance and time, the fall's condition, trunk lean, peak vertical ground
        force, gross metabolic cost of transport and power, effort, soft-limit torques;
        :data:`~myotendon.walker.gait.METRIC_UNITS`), the status (``status_name``
        ``"terminated"`` for a fall), the recorded arrays and the metered ``energy``.
    """
    duration = positive("duration", duration)
    dt = positive("dt", dt)
    if record_every is None:
        record_every = 0.001 if duration <= 60.0 else 0.005
    every = max(1, round(positive("record_every", record_every) / dt))
    pushes = [_push(p) for p in pushes]
    t0 = time.perf_counter()
    model = WalkerModel(ground=ground)
    sim = walker_simulator(gains, dt=dt, ground=ground, speed=speed, pushes=pushes, loop=loop,
                           model=model, energy=energy)
    n_steps = n_steps_for(duration, sim.dt)
    t_run = time.perf_counter()
    rec = sim.run(n_steps, every=every, moment_arms=False, progress=progress)
    wall_run = time.perf_counter() - t_run
    p = model.muscles.packed
    f = forces_array(p, sim.muscle_model.form, rec.l_mtu, rec.l_ce, rec.v_ce, rec.a)
    muscles = {"u": rec.u, "a": rec.a, "l_ce": rec.l_ce, "v_ce": rec.v_ce, "l_mtu": rec.l_mtu,
               "f_se": f[3]}
    status = status_fields(sim)
    gain_desc = gains if isinstance(gains, str) else ("dict" if isinstance(gains, dict)
                                                      else str(gains))
    meta = {"model": "Geyer & Herr 2010 walker", "gains": gain_desc, "ground": ground,
            "dt": sim.dt, "duration": n_steps * sim.dt, "speed0": speed,
            "pushes": [list(p) for p in pushes], "record_every": every * sim.dt, "loop": loop,
            "energy": None if sim.energy_model is None else model_name(sim.energy_model),
            "clamped_excitations": int(sim.counters[C_CLAMPED]), "wall_time_run_s": wall_run,
            "wall_time_s": time.perf_counter() - t0,
            "real_time_factor": (status["t_end"] / wall_run) if wall_run > 0 else math.inf}
    res = from_record(model, rec, sim.dt, muscles, status, meta, OUT_ADR, sim.energy_result())
    if out is not None:
        folder = Path(out)
        res.save(folder)
        if figures:
            from myotendon.walker.figures import save_gait_figures

            save_gait_figures(res, folder, animation=animation)
    return res


def _push(p: Sequence[float]) -> Push:
    if len(p) != 3:
        raise ParameterError(f"a push is (force [N], start [s], duration [s]), got {p!r}")
    force, t0, dur = (float(v) for v in p)
    if not (math.isfinite(force) and abs(force) <= 1e4):
        raise ParameterError(f"push force must be finite and at most 1e4 N, got {force!r}")
    if not (math.isfinite(t0) and t0 >= 0):
        raise ParameterError(f"push start must be >= 0 s, got {t0!r}")
    if not (math.isfinite(dur) and dur > 0):
        raise ParameterError(f"push duration must be > 0 s, got {dur!r}")
    return (force, t0, dur)


def describe(res: WalkResult) -> str:
    """The metrics as lines of text."""
    m = res.metrics
    lines = [res.message]

    def fmt(key, unit, scale=1.0, digits=3):
        v = m.get(key)
        return "n/a" if v is None or (isinstance(v, float) and np.isnan(v)) else \
            f"{v * scale:.{digits}g} {unit}"

    lines += [f"walking speed        {fmt('speed', 'm/s')}",
              f"step length          {fmt('step_length', 'm')}",
              f"cadence              {fmt('cadence', 'steps/min')}",
              f"stance fraction      {fmt('stance_fraction', '%', 100)}",
              f"double support       {fmt('double_support_fraction', '%', 100)}",
              f"trunk lean           {fmt('trunk_lean_mean', 'deg')} "
              f"(sd {fmt('trunk_lean_sd', 'deg')})",
              f"peak vertical GRF    {fmt('peak_vertical_grf', 'body weights')} "
              f"(max {fmt('peak_vertical_grf_max', 'body weights')})",
              f"cost of transport    {fmt('cost_of_transport', 'J/(kg m)')} gross"
              + (f" ({res.meta['energy']}; humans about {HUMAN_COT[0]:g}-{HUMAN_COT[1]:g} "
                 f"near 1.3 m/s)" if res.meta.get("energy") else " (no energy metered)"),
              f"metabolic power      {fmt('metabolic_power', 'W/kg')} gross",
              f"distance, time       {m['distance']:.4g} m in {m['time']:.4g} s"
              + (f"; fell: {m['fall']}" if m.get("fall") else ""),
              f"strides measured     {m['strides']}",
              f"real time factor     {res.meta['real_time_factor']:.3g}x"]
    return "\n".join(lines)
