"""The GH2010 walker's cost per step against a bare ``mj_step`` of the same body, measured in
one run, with where the time goes, and its gait metrics at dt and dt/2 (issue #15).

    .venv/bin/python benchmarks/walker.py [--steps 20000] [--gait-seconds 30]

Prints the cost of a bare ``mj_step`` of the walker's body (no muscles, no contact: the
baseline) and of the walker's whole compiled step from a walking state, each stage timed alone at a walking state, and the walk's speed and step length at ``dt`` and
``dt/2``. Timings are the best of ``--repeat`` rounds (the
machine is shared), each variant interleaved with the baseline.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from myotendon._jit import kernel  # noqa: E402
from myotendon.mujoco._capi import mj_step1, mj_step2  # noqa: E402
from myotendon.mujoco.loop import mj_step_n, run_steps  # noqa: E402
from myotendon.integrate import step_muscles  # noqa: E402
from myotendon.mujoco.simulator import copy_kind  # noqa: E402
from myotendon.mujoco.stages import (  # noqa: E402
    apply_forces,
    apply_tension,
    control,
    sense_paths,
)
from myotendon.walker import walk  # noqa: E402
from myotendon.walker.build import walker_simulator  # noqa: E402


@kernel
def _split_n(m_ptr, d_ptr, n):
    for _ in range(n):
        mj_step1(m_ptr, d_ptr)
        mj_step2(m_ptr, d_ptr)


@kernel
def _forces_n(forces, engine, n, k):
    for _ in range(n):
        for j in range(engine.qfrc_applied.shape[0]):
            engine.qfrc_applied[j] = 0.0
        apply_forces(forces, engine, k)


@kernel
def _control_n(ctrl, engine, muscles, state, n, k):
    for _ in range(n):
        control(ctrl, k, engine, muscles, state)


def _walking(dt=0.001, seconds=3.0):
    sim = walker_simulator(dt=dt)
    sim.step(round(seconds / dt))
    assert sim.status == 0, sim.message()
    return sim


def _time(fn, n, repeat):
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        fn(n)
        best = min(best, time.perf_counter() - t)
    return best / n


def _loop_cost(sim, n, repeat):
    """The walker's whole compiled step, from one walking state each round."""
    snap = sim.snapshot()

    def go(n_steps):
        sim.restore(snap)
        run_steps(sim.engine, sim.paths, sim.muscle_model, sim.state, sim._source.kind,
                  sim.forces, sim.termination, sim._no_record, sim.counters, n_steps, sim.dt,
                  False)
        assert sim.status == 0, sim.message()

    go(10)
    return _time(go, n, repeat)


@kernel
def _muscles_n(paths, engine, muscles, state, n, dt):
    for _ in range(n):
        sense_paths(paths, engine, dt, state.l_now, state.l_mtu)
        step_muscles(muscles.method, muscles.p, muscles.form, state.u, state.l_now, state.l_mtu,
                     state.a, state.l_ce, state.v_ce, state.history)
        for j in range(engine.qfrc_applied.shape[0]):
            engine.qfrc_applied[j] = 0.0
        apply_tension(paths, engine, muscles.p, state.l_mtu, state.l_ce)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--gait-seconds", type=float, default=30.0)
    args = ap.parse_args()
    n, rep = args.steps, args.repeat

    sim = _walking()
    m, d = sim.m, sim.d
    bare_m = mujoco.MjModel.from_xml_string(_xml())
    bare_d = mujoco.MjData(bare_m)

    def bare(k):
        mujoco.mj_resetData(bare_m, bare_d)
        bare_d.qpos[:] = d.qpos
        mj_step_n(bare_m._address, bare_d._address, k)

    def split(k):
        mujoco.mj_resetData(bare_m, bare_d)
        bare_d.qpos[:] = d.qpos
        _split_n(bare_m._address, bare_d._address, k)

    bare(10), split(10)
    t_bare = _time(bare, n, rep)
    t_split = _time(split, n, rep)
    t_walker = _loop_cost(sim, n, rep)
    t_bare = min(t_bare, _time(bare, n, rep))

    # the stages alone, at a walking state (after mj_step1)
    snap = sim.snapshot()
    reflex = copy_kind(snap.controller)
    mujoco.mj_step1(m, d)
    k = sim.step_index
    st = copy_kind(sim.state)
    _forces_n(sim.forces, sim.engine, 10, k)
    _control_n(reflex, sim.engine, sim.muscle_model, sim.state, 10, k)
    _muscles_n(sim.paths, sim.engine, sim.muscle_model, st, 10, sim.dt)
    t_f = _time(lambda c: _forces_n(sim.forces, sim.engine, c, k), n, rep)
    t_c = _time(lambda c: _control_n(reflex, sim.engine, sim.muscle_model, sim.state, c, k), n,
                rep)
    t_m = _time(lambda c: _muscles_n(sim.paths, sim.engine, sim.muscle_model, st, c, sim.dt), n,
                rep)
    print(f"dt = {sim.dt * 1e3:g} ms, {n} steps per round, best of {rep} rounds; the machine "
          f"is shared, so timings are noisy\n")
    print(f"{'':52s} {'us/step':>8s} {'x mj_step':>9s}")
    rows = [("bare mj_step (same body, no muscles, no contact)", t_bare),
            ("the walker's whole step (compiled loop)", t_walker),
            ("where it goes:  mj_step1 + mj_step2", t_split),
            ("                14 muscles: lever paths, implicit step, torques", t_m),
            ("                reflex law: sensors, delays, 14 excitations", t_c),
            ("                ground + soft limits, implicit solve", t_f),
            ("                rest (loop, checks, termination)",
             max(t_walker - t_split - t_m - t_c - t_f, 0.0))]
    for name, t in rows:
        print(f"{name:52s} {t * 1e6:8.2f} {t / t_bare:9.2f}")
    print(f"\nwalker: {t_walker / sim.dt:.4f} s wall per simulated second, "
          f"{sim.dt / t_walker:.0f}x real time; {t_walker / t_bare:.2f}x a bare mj_step "
          f"(target <= 1.5x)")

    # gait metrics at dt and dt/2
    print(f"\ngait over {args.gait_seconds:g} s (2006 gains, Geyer's ground):")
    out = {}
    for dt in (0.001, 0.0005):
        res = walk(args.gait_seconds, dt=dt, record_every=0.001, figures=False)
        out[dt] = res.metrics
        print(f"  dt = {dt * 1e3:g} ms: {res.message}; speed {res.metrics['speed']:.4f} m/s, "
              f"step length {res.metrics['step_length']:.4f} m, cadence "
              f"{res.metrics['cadence']:.2f}/min")
    for key in ("speed", "step_length"):
        a, b = out[0.001][key], out[0.0005][key]
        print(f"  {key}: dt differs from dt/2 by {100 * (a - b) / b:+.2f} % (target: 1 %)")


def _xml() -> str:
    from importlib import resources

    return resources.files("myotendon.walker.data").joinpath("gh2010_walker.xml").read_text()


if __name__ == "__main__":
    main()
