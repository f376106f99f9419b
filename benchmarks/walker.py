"""The GH2010 walker's cost per step against a bare ``mj_step`` of the same body, measured in
one run: where the time goes, what metering energy costs, and the gait at dt and dt/2
(issue #15).

    .venv/bin/python benchmarks/walker.py [--steps 4000] [--repeat 7] [--gait-seconds 30]

Prints, interleaved round by round and taking the best of ``--repeat`` rounds (the machine is
shared; the whole-step times are the thread's CPU time, ``time.thread_time``):

- the baseline: a bare ``mj_step`` of the walker's body (no muscles, no contact), with MuJoCo's
  profiling timer callback unset (``mjcb_time``: the C library's default and how the coupled
  loop runs, :func:`myotendon.mujoco._capi.timer_off`) and set (how the ``mujoco`` Python
  package leaves it, so how ``mujoco.mj_step`` runs from Python); ratios are to the first;
- the walker's whole compiled step over ``--steps`` steps of real walking (from one state of a
  walk each round), without and with the energy meter (Wang 2012): the cost of metering; and
  stepping MuJoCo by its whole ``mj_step1``/``mj_step2`` instead of the lean pipeline
  (``pipeline="mujoco"``, the same bits); and with the ground's solve of an earlier commit (``--before``, default the dense ``nv x nv``
  solve of ``b7b93dd``), loaded from git beside this one: before and after in one run; and with
  MuJoCo's timer left on, as the loop ran before it unset it; and the same loop compiled with
  Numba's reference counting (as it was before ``run_steps`` dropped it), in this process;
- where the time goes: the same steps with a timestamp (``clock_gettime``, wall time: best of
  the rounds) between the stages, each stage's share at the real states of the walk, the
  timer's own cost subtracted (the timestamps change how the loop compiles, so the shares are
  not each stage's own cost: ``benchmarks/walker_stages.py`` measures that);
- the gait (speed, step length) at 1, 0.5 and 0.25 ms (``--gait-seconds``; the reflex
  delays of 5, 10 and 20 ms must be whole steps, so 2 ms is not a step the walker takes).
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import ctypes.util
import importlib.util
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# a Numba cache of this process's own: the loop compiled for the earlier commit's ground kind
# must not go into the package's cache, where other processes could not load its types
os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="walker_bench_numba_")

import llvmlite.binding as llvm
import mujoco
import numba
import numpy as np
from numba import types

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from myotendon._jit import FASTMATH, kernel  # noqa: E402
from myotendon.integrate import step_muscles  # noqa: E402
from myotendon.mujoco._capi import timer_off  # noqa: E402
from myotendon.mujoco.loop import (  # noqa: E402
    engine_dynamics,
    engine_failure,
    engine_positions,
    mj_step_n,
    run_steps,
)
from myotendon.mujoco.stages import (  # noqa: E402
    C_CLAMPED,
    C_STEP,
    apply_forces,
    apply_tension,
    check_termination,
    control,
    sense_paths,
)
from myotendon.meter import meter  # noqa: E402
from myotendon.walker import walk  # noqa: E402
from myotendon.walker.build import walker_simulator  # noqa: E402

llvm.load_library_permanently(ctypes.util.find_library("c"))
_clock_gettime = types.ExternalFunction("clock_gettime", types.int32(types.int32, types.uintp))
_MONOTONIC = 1

STAGES = ("MuJoCo: positions, velocities", "checks + termination", "reflex law",
          "energy meter", "lever paths", "14 muscles (implicit step)", "tensions -> torques",
          "ground + limits (implicit)", "MuJoCo: accelerations, Euler")


@kernel(inline="always")
def _now(ts):
    _clock_gettime(_MONOTONIC, ts.ctypes.data)
    return ts[0] * 1_000_000_000 + ts[1]


@kernel
def _timer_cost(ts, n):
    t0 = _now(ts)
    acc = 0
    for _ in range(n):
        a = _now(ts)
        acc += _now(ts) - a
    return (_now(ts) - t0) / n, acc / n


@kernel
def _profiled_steps(engine, paths, muscles, state, ctrl, forces, term, counters, n_steps, dt,
                    ts, acc):
    """The loop of :func:`myotendon.mujoco.loop.run_steps` (recording off) with a timestamp
    between the stages; ``acc[s]`` gathers stage ``s``'s nanoseconds."""
    for _ in range(n_steps):
        k = counters[C_STEP]
        t0 = _now(ts)
        engine_positions(engine)
        t1 = _now(ts)
        status, info = engine_failure(engine)
        cond = check_termination(term, engine, k)
        if status != 0 or cond >= 0:
            return k
        t2 = _now(ts)
        counters[C_CLAMPED] += control(ctrl, k, engine, muscles, state)
        t3 = _now(ts)
        meter(muscles.meter, muscles.p, muscles.form, state.u, state.a, state.l_mtu, state.l_ce,
              state.v_ce, state.acc, k)
        t4 = _now(ts)
        sense_paths(paths, engine, dt, state.l_now, state.l_mtu)
        t5 = _now(ts)
        step_muscles(muscles.method, muscles.p, muscles.form, state.u, state.l_now, state.l_mtu,
                     state.a, state.l_ce, state.v_ce, state.history)
        t6 = _now(ts)
        for j in range(engine.qfrc_applied.shape[0]):
            engine.qfrc_applied[j] = 0.0
        if apply_tension(paths, engine, muscles.p, state.l_mtu, state.l_ce) >= 0:
            return k
        t7 = _now(ts)
        apply_forces(forces, engine, k)
        t8 = _now(ts)
        engine_dynamics(engine, dt)
        t9 = _now(ts)
        counters[C_STEP] = k + 1
        acc[0] += t1 - t0
        acc[1] += t2 - t1
        acc[2] += t3 - t2
        acc[3] += t4 - t3
        acc[4] += t5 - t4
        acc[5] += t6 - t5
        acc[6] += t7 - t6
        acc[7] += t8 - t7
        acc[8] += t9 - t8
    return -1


ROOT = Path(__file__).resolve().parents[1]

# run_steps as it was compiled before (with reference counting); not cached: its cache entry
# would be taken for run_steps' own
_counted_steps = numba.njit(cache=False, nogil=True, fastmath=set(FASTMATH),
                            error_model="numpy")(run_steps.py_func)


def _ground_module(rev: str):
    """``myotendon/mujoco/ground.py`` as it was at ``rev``, imported under another name (its
    kinds are classes of their own, registered beside today's)."""
    text = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:src/myotendon/mujoco/ground.py"],
                          check=True, capture_output=True, text=True).stdout
    folder = Path(tempfile.mkdtemp(prefix="ground_before_"))
    path = folder / "ground_before.py"
    path.write_text(text)
    spec = importlib.util.spec_from_file_location("ground_before", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["ground_before"] = mod
    spec.loader.exec_module(mod)
    return mod


def _with_ground(sim, module):
    """``sim`` (a fresh walker simulator) with its ground built by ``module`` instead."""
    from myotendon.walker.model import M_BODY, POINTS, G

    m = sim.model.mj_model
    params = module.ground_params(k_z=M_BODY * G / 0.01, k_x=M_BODY * G / 0.1)
    sim.forces = module.geyer_ground(m, list(POINTS), params, sim.dt, limits=sim.model.limits())
    return sim


def _walking(energy, dt=0.001, seconds=3.0, ground=None, pipeline=None):
    sim = walker_simulator(dt=dt, energy=energy, pipeline=pipeline)
    if ground is not None:
        # the same start: reset again after the ground changed (its userdata is zero at reset)
        from myotendon.control.gh2010 import GH2010Reflex
        from myotendon.walker.build import layout

        _with_ground(sim, ground)
        start = sim.model.start(1.3)
        sim.reset(GH2010Reflex(layout(sim.model), "2006"), qpos0=start.qpos, qvel0=start.qvel,
                  a0=np.full(sim.model.n_muscles, start.a0))
    sim.step(round(seconds / dt))
    assert sim.status == 0, sim.message()
    return sim


def _xml() -> str:
    from importlib import resources

    return resources.files("myotendon.walker.data").joinpath("gh2010_walker.xml").read_text()


class Bench:
    """The walker (two simulators: metered and not) at one state of a walk, and a bare body."""

    def __init__(self, n: int, before: str):
        self.n = n
        self.sims = {"plain": _walking(None), "metered": _walking("wang2012"),
                     "full": _walking(None, pipeline="mujoco")}
        if before != "none":
            self.sims["before"] = _walking(None, ground=_ground_module(before))
        self.snaps = {k: s.snapshot() for k, s in self.sims.items()}
        self.bare_m = mujoco.MjModel.from_xml_string(_xml())
        self.bare_d = mujoco.MjData(self.bare_m)
        self.qpos = self.sims["plain"].d.qpos.copy()
        self.qvel = self.sims["plain"].d.qvel.copy()
        self.ts = np.zeros(2, dtype=np.int64)
        self.acc = np.zeros(len(STAGES), dtype=np.int64)

    def _bare_reset(self):
        mujoco.mj_resetData(self.bare_m, self.bare_d)
        self.bare_d.qpos[:] = self.qpos
        self.bare_d.qvel[:] = self.qvel

    def bare(self, timer: bool = False) -> float:
        self._bare_reset()
        with contextlib.nullcontext() if timer else timer_off():
            t = time.thread_time()
            mj_step_n(self.bare_m._address, self.bare_d._address, self.n)
            return (time.thread_time() - t) / self.n

    def walker(self, which: str, timer: bool = False, counted: bool = False) -> float:
        sim = self.sims[which]
        sim.restore(self.snaps[which])
        loop = _counted_steps if counted else run_steps
        with contextlib.nullcontext() if timer else timer_off():
            t = time.thread_time()
            loop(sim.engine, sim.paths, sim.muscle_model, sim.state, sim._source.kind,
                      sim.forces, sim.termination, sim._no_record, sim.counters, self.n, sim.dt,
                      False)
            dt = time.thread_time() - t
        assert sim.status == 0, sim.message()
        return dt / self.n

    def profiled(self, which: str = "plain") -> np.ndarray:
        sim = self.sims[which]
        sim.restore(self.snaps[which])
        self.acc[:] = 0
        with timer_off():
            stop = _profiled_steps(sim.engine, sim.paths, sim.muscle_model, sim.state,
                                   sim._source.kind, sim.forces, sim.termination,
                                   sim.counters, self.n, sim.dt, self.ts, self.acc)
        assert stop < 0, f"the profiled walk stopped at step {stop}"
        return self.acc / self.n * 1e-9


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=4000, help="steps of walking per round")
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--gait-seconds", type=float, default=30.0)
    ap.add_argument("--no-gait", action="store_true", help="skip the gait at several dt")
    ap.add_argument("--before", default="b7b93dd",
                    help="commit whose ground solve to compare ('none': skip it)")
    args = ap.parse_args()
    b = Bench(args.steps, args.before)
    kinds = [w for w in ("plain", "metered", "full", "before") if w in b.sims]
    # compile and warm up everything first
    for w in kinds:
        b.walker(w)
        b.profiled(w)
    b.bare(), b.walker("plain", counted=True), _timer_cost(b.ts, 100)
    best = {k: np.inf for k in ("bare", "bare_timer", "plain", "metered", "full", "before",
                                "timer", "counted", "as_before")}
    stages = {w: np.full(len(STAGES), np.inf) for w in kinds}
    timer = np.inf
    for _ in range(args.repeat):
        best["bare"] = min(best["bare"], b.bare())
        best["bare_timer"] = min(best["bare_timer"], b.bare(timer=True))
        for w in kinds:
            best[w] = min(best[w], b.walker(w))
        best["timer"] = min(best["timer"], b.walker("plain", timer=True))
        best["counted"] = min(best["counted"], b.walker("plain", counted=True))
        best["as_before"] = min(best["as_before"], b.walker("plain", timer=True, counted=True))
        for w in stages:
            stages[w] = np.minimum(stages[w], b.profiled(w))
        timer = min(timer, _timer_cost(b.ts, 20000)[1] * 1e-9)
    t_bare = best["bare"]
    print(f"dt = 1 ms, {args.steps} steps of walking (2006 gains, from t = 3 s) per round, best "
          f"of {args.repeat} rounds interleaved; the machine is shared\n")
    print(f"{'':56s} {'us/step':>8s} {'x mj_step':>9s}")

    def row(name, t):
        print(f"{name:56s} {t * 1e6:8.3f} {t / t_bare:9.2f}")

    row("bare mj_step (same body, no muscles, no contact)", t_bare)
    row("bare mj_step, MuJoCo's profiling timer on (mujoco's default)", best["bare_timer"])
    row("walker, whole step, as before (both of the next two)", best["as_before"])
    row("walker, whole step, MuJoCo's profiling timer left on", best["timer"])
    row("walker, whole step, loop with reference counting (before)", best["counted"])
    if "before" in b.sims:
        row(f"walker, whole step, ground solve of {args.before} (before)", best["before"])
    row("walker, whole step, MuJoCo's whole mj_step1/mj_step2 (before)", best["full"])
    row("walker, whole step (compiled loop, no energy meter)", best["plain"])
    row("walker, whole step, Wang 2012 metered in the loop", best["metered"])
    print(f"\nmetering energy costs {100 * (best['metered'] / best['plain'] - 1):+.1f} % of the "
          f"walker's step (target <= 10 %)")
    print(f"\nwhere the time goes (the same steps with {len(STAGES) + 1} timestamps per step; "
          f"one costs {timer * 1e9:.0f} ns, subtracted):")
    print(f"{'':44s} {'mj_step':>8s} {'lean':>8s} {'x mj_step':>9s} {'metered':>8s}  (us/step)")
    print(f"{'':44s} {'1 and 2':>8s}")
    net = {w: np.maximum(v - timer, 0.0) for w, v in stages.items()}
    for j, name in enumerate(STAGES):
        print(f"{'  ' + name:44s} {net['full'][j] * 1e6:8.3f} {net['plain'][j] * 1e6:8.3f} "
              f"{net['plain'][j] / t_bare:9.2f} {net['metered'][j] * 1e6:8.3f}")
    print(f"{'  sum of the stages':44s} {net['full'].sum() * 1e6:8.3f} "
          f"{net['plain'].sum() * 1e6:8.3f} {net['plain'].sum() / t_bare:9.2f} "
          f"{net['metered'].sum() * 1e6:8.3f}")
    print("  (the timestamps change the code they time, so these shares are not each stage's own "
          "cost:\n   benchmarks/walker_stages.py measures that, the step compiled with one stage "
          "run twice)")
    print(f"\nwalker: {best['plain'] / 1e-3:.4f} s wall per simulated second, "
          f"{1e-3 / best['plain']:.0f}x real time; {best['plain'] / t_bare:.2f}x a bare "
          f"mj_step with the timer off as in the loop (target <= 1.5x), "
          f"{best['plain'] / best['bare_timer']:.2f}x one with mujoco's default timer")
    if args.no_gait:
        return
    print(f"\ngait over {args.gait_seconds:g} s (2006 gains, Geyer's ground), metrics over the "
          f"steady strides:")
    out = {}
    for dt in (0.001, 0.0005, 0.00025):
        res = walk(args.gait_seconds, dt=dt, record_every=0.001,
                   figures=False)
        out[dt] = res.metrics
        m = res.metrics
        print(f"  dt = {dt * 1e3:5g} ms: {res.message}; speed {m['speed']:.4f} m/s, step "
              f"length {m['step_length']:.4f} m, cadence {m['cadence']:.2f}/min, CoT "
              f"{m['cost_of_transport']:.3f} J/(kg m)")
    for dt in (0.001, 0.0005):
        for key in ("speed", "step_length"):
            a, c = out[dt][key], out[dt / 2][key]
            print(f"  {key:12s} at {dt * 1e3:g} ms vs {dt * 500:g} ms: {100 * (a - c) / c:+.2f} %"
                  f" (target 1 %)")


if __name__ == "__main__":
    main()
