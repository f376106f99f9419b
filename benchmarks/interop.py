"""A converted MyoSuite model in our coupled loop against MuJoCo's own muscles on the same model
and step, side by side in one run (issue #12).

Model: myo-sim's ``myolegs`` (80 MuJoCo ``<muscle>`` actuators, 29 joints, wrapping tendons),
built by ``myo_sim.load_spec`` at its own time step and integrator, from its initial pose, with
a constant excitation (``--u``, default 0.2) from t = 0: the legs fall and land on the floor
within the run, the same for every row.

Rows, each the cost of one step over ``--steps`` steps from the same start, in CPU time of the
running thread (``time.thread_time``: the time other processes on a shared machine take is not
counted, as wall time would count it):

* ``mujoco_muscle``: the model as myo-sim builds it, MuJoCo's own muscles (rigid tendon,
  activation dynamics), ``ctrl = u``, ``mj_step`` called in compiled code (Numba through
  ``myotendon.mujoco._capi``: no Python per step). The baseline.
* ``ours``: the same model through ``myotendon.interop.load`` (every MuJoCo muscle replaced by
  a compliant Geyer muscle on the same tendon), ``Simulator.step``: the compiled coupled loop,
  implicit muscle step, nothing recorded.
* ``ours_rows``: ``Simulator.run(every=1, moment_arms=False)``: every step recorded (joint
  state, tendon lengths, muscle state), no moment arms.
* ``ours_default``: ``Simulator.run(every=1, moment_arms=True)``, the recording of
  ``model.simulate``'s defaults: every step, moment arms included (80 x nv numbers a step).
* ``mujoco_tendon_actuators``: the converted model (80 plain tendon actuators, no muscles) at
  ``ctrl = 0`` through ``mj_step`` compiled: MuJoCo's share of our step, so
  ``ours - mujoco_tendon_actuators`` is what our muscle stages cost, and ``mujoco_muscle -
  mujoco_tendon_actuators`` what MuJoCo's muscles cost.

A round resets every row to the same initial state and runs them over the same stretch of their
trajectories in ``--segments`` pieces, the rows taking turns piece by piece (the machine is
shared: a change of load touches every row alike). Each row's figure is the minimum over the
rounds with the median beside it; the ratio of each round (ours over MuJoCo's muscles in the
same round) is printed as its range and median.

    python benchmarks/interop.py [--steps 2000] [--rounds 7] [--u 0.2] [--quick]

prints a table and the ratio ``ours / mujoco_muscle`` (target <= 1.15), and writes
benchmarks/out/interop.json. Needs myo-sim (``pip install myo-sim``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
import warnings
from pathlib import Path

import mujoco
import numpy as np
from tqdm import tqdm

import myotendon
import myotendon.interop as mi
from myotendon.mujoco import loop as _loop

HERE = Path(__file__).resolve().parent
TARGET = 1.15


class MujocoRow:
    """MuJoCo alone: ``mj_step`` in compiled code from ``qpos0`` at rest with ``ctrl = u``."""

    def __init__(self, m: mujoco.MjModel, u: float):
        self.m, self.u = m, u
        self.d = mujoco.MjData(m)

    def reset(self) -> None:
        mujoco.mj_resetData(self.m, self.d)
        self.d.ctrl[:] = self.u
        mujoco.mj_forward(self.m, self.d)

    def advance(self, n_steps: int) -> float:
        t0 = time.thread_time()
        _loop.mj_step_n(self.m._address, self.d._address, n_steps)
        cpu = time.thread_time() - t0
        if not np.all(np.isfinite(self.d.qpos)):
            raise RuntimeError("MuJoCo's run diverged")
        return cpu


class OursRow:
    """Our compiled coupled loop; ``record``: "none" (``Simulator.step``), "rows"
    (``Simulator.run(every=1, moment_arms=False)``) or "default" (``run(every=1,
    moment_arms=True)``, what ``simulate`` records by default)."""

    def __init__(self, model, u: float, record: str):
        self.sim, self.u, self.record = model.simulator(), u, record

    def reset(self) -> None:
        self.sim.reset(excitation=self.u)

    def advance(self, n_steps: int) -> float:
        t0 = time.thread_time()
        if self.record == "none":
            self.sim.step(n_steps)
        else:
            self.sim.run(n_steps, every=1, moment_arms=(self.record == "default"))
        cpu = time.thread_time() - t0
        if self.sim.status != 0:
            raise RuntimeError(f"our run stopped: {self.sim.message()}")
        return cpu


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="myolegs", help="a myo-sim model name")
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--segments", type=int, default=10,
                        help="stretches each round is cut into, the rows taking turns")
    parser.add_argument("--u", type=float, default=0.2, help="constant excitation")
    parser.add_argument("--quick", action="store_true", help="2 rounds of 300 steps")
    args = parser.parse_args(argv)
    if args.quick:
        args.rounds, args.steps, args.segments = 2, 300, 3
    try:
        import myo_sim
    except ImportError:
        print("myo-sim is not installed: pip install myo-sim")
        return 1

    spec = myo_sim.load_spec(args.model)
    m_mj = spec.copy().compile()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the fallbacks are reported by the conversion itself
        model = mi.load(spec)
    rows = {"mujoco_muscle": MujocoRow(m_mj, args.u),
            "ours": OursRow(model, args.u, "none"),
            "ours_rows": OursRow(model, args.u, "rows"),
            "ours_default": OursRow(model, args.u, "default"),
            "mujoco_tendon_actuators": MujocoRow(model.mj_model, 0.0)}
    seg = max(1, args.steps // args.segments)
    for row in rows.values():  # compile (or load the cache) and warm every row once
        row.reset()
        row.advance(10)
    # Each round runs every row over the same stretch of its trajectory, segment by segment,
    # the rows taking turns within a segment: a change of load on the shared machine then
    # touches every row alike.
    times: dict[str, list[float]] = {k: [] for k in rows}
    for _ in tqdm(range(args.rounds), desc="rounds"):
        walls = dict.fromkeys(rows, 0.0)
        for row in rows.values():
            row.reset()
        for _ in range(args.segments):
            for name, row in rows.items():
                walls[name] += row.advance(seg)
        for name in rows:
            times[name].append(walls[name] / (seg * args.segments))

    best = {k: float(np.min(v)) for k, v in times.items()}
    med = {k: float(np.median(v)) for k, v in times.items()}
    ratio = best["ours"] / best["mujoco_muscle"]
    print(f"{args.model}: {model.n_muscles} muscles, nq {m_mj.nq}, nv {m_mj.nv}, dt "
          f"{m_mj.opt.timestep:g} s, integrator "
          f"{mujoco.mjtIntegrator(int(m_mj.opt.integrator)).name}, u = {args.u:g}; "
          f"{args.rounds} rounds x {args.steps} steps; MuJoCo {mujoco.__version__}, "
          f"load {os.getloadavg()[0]:.1f}")
    ratios = [o / b for o, b in zip(times["ours"], times["mujoco_muscle"])]
    print("CPU time per step (thread_time), minimum and median over the rounds")
    print(f"{'row':<26} {'us/step min':>12} {'median':>9} {'/ MuJoCo muscle':>16}")
    for k in rows:
        print(f"{k:<26} {best[k] * 1e6:12.1f} {med[k] * 1e6:9.1f} "
              f"{best[k] / best['mujoco_muscle']:16.3f}")
    ours_muscles = best["ours"] - best["mujoco_tendon_actuators"]
    mj_muscles = best["mujoco_muscle"] - best["mujoco_tendon_actuators"]
    print(f"muscle stages: ours {ours_muscles * 1e6:.1f} us/step, MuJoCo's muscles "
          f"{mj_muscles * 1e6:.1f} us/step (each row minus mujoco_tendon_actuators)")
    print(f"ratio ours / MuJoCo muscle = {ratio:.3f} (minima; target <= {TARGET}); per round "
          f"{min(ratios):.3f}..{max(ratios):.3f}, median {float(np.median(ratios)):.3f}; with "
          f"simulate()'s default recording (every step, moment arms) "
          f"{best['ours_default'] / best['mujoco_muscle']:.3f}")

    result = {"model": args.model, "n_muscles": model.n_muscles, "nv": int(m_mj.nv),
              "dt": float(m_mj.opt.timestep), "u": args.u, "steps": args.steps,
              "rounds": args.rounds, "per_step_us_min": {k: v * 1e6 for k, v in best.items()},
              "per_step_us_median": {k: v * 1e6 for k, v in med.items()},
              "ratio_ours_to_mujoco_muscle": ratio, "ratios_per_round": ratios,
              "target": TARGET, "segments": args.segments,
              "versions": {"myotendon": myotendon.__version__, "mujoco": mujoco.__version__,
                           "myo_sim": getattr(myo_sim, "__version__", "?"),
                           "python": platform.python_version(), "cpus": os.cpu_count()},
              "loadavg": os.getloadavg()[0],
              "command": " ".join([Path(sys.executable).name, *sys.argv])}
    out = HERE / "out"
    out.mkdir(exist_ok=True)
    (out / "interop.json").write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {out / 'interop.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
