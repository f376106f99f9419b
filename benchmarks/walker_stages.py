"""Each stage's own cost in the walker's compiled step: its marginal cost, the step compiled with
that one stage run a second time (issue #15).

    .venv/bin/python benchmarks/walker_stages.py [--rounds 15] [--steps 4000] [--stages ...]

Timestamps between the stages change the code they time (``benchmarks/walker.py``'s split: LLVM
no longer schedules or vectorizes across them), and a sampled profile puts time on instructions
whose work other work may hide. So here the compiled loop ``run_steps`` is compiled again, once
per stage, from its own source with that stage called twice: first on scratch copies of what it
writes (so the walk itself is unchanged), then as usual. A stage's marginal cost is how much
slower that loop is than the unchanged one (``base``), both compiled in this process the same
way and timed interleaved, round by round, over ``--steps`` steps of real walking from t = 3 s
(2006 gains, dt = 1 ms, the lean pipeline, no energy meter), best of ``--rounds`` rounds of CPU
time (``time.thread_time``), beside a bare ``mj_step`` of the same body. The muscles' and the
reflex law's second call first copies the muscle state to its scratch: their cost is measured
against a loop that copies it and calls nothing (``copy``).

Each doubled loop's final state must equal the unchanged loop's to the bit; a stage whose second
call changed the walk is reported and the script exits with status 1. The marginal costs need
not add up to the step: what a stage's work overlaps with is hidden in both loops; what is left
after them is MuJoCo's stages and the loop's own bookkeeping.
"""

from __future__ import annotations

import argparse
import hashlib
import inspect
import sys
import textwrap
import time
from pathlib import Path

import mujoco
import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

import myotendon.mujoco.loop as loop  # noqa: E402
from myotendon._jit import FASTMATH  # noqa: E402
from myotendon.mujoco._capi import timer_off  # noqa: E402
from myotendon.mujoco.simulator import copy_kind  # noqa: E402
from myotendon.walker.build import walker_simulator  # noqa: E402

_STATE_FIELDS = ("u", "a", "l_ce", "v_ce", "l_now", "l_mtu", "history")
"""The muscle state a scratch call of the muscles or the reflex law reads, copied first."""

_COPY = "COPY_STATE"
STAGES: dict[str, tuple[str, str, str]] = {
    # name: (what it is, the line of run_steps it precedes, the lines inserted before it)
    "copy": ("copying the muscle state (the reference of muscles and reflex law)",
             "        sense_paths(", f"        {_COPY}\n"),
    "checks": ("MuJoCo's warnings and a huge state (engine_failure)",
               "        cond = check_termination(",
               "        s_, i_ = engine_failure(engine)\n"
               "        counters[C_CLAMPED] += s_ + i_\n"),
    "reflex law": ("sensors, delay lines, 14 excitations (control)",
                   "        counters[C_CLAMPED] += control(",
                   f"        {_COPY}\n        control(ctrl2, k, engine, muscles, state2)\n"),
    "lever paths": ("lengths and speeds of the 14 muscles (sense_paths)",
                    "        sense_paths(",
                    "        sense_paths(paths, engine, dt, state2.l_now, state2.l_mtu)\n"),
    "muscles": ("the 14 muscles' implicit step (step_muscles)",
                "        step_muscles(",
                f"        {_COPY}\n        step_muscles(muscles.method, muscles.p, muscles.form,"
                " state2.u, state2.l_now, state2.l_mtu, state2.a, state2.l_ce, state2.v_ce,"
                " state2.history)\n"),
    "tensions": ("tensions to joint torques (apply_tension)",
                 "        bad = apply_tension(",
                 "        apply_tension(paths, engine2, muscles.p, state.l_mtu, state.l_ce)\n"),
    "ground + limits": ("Geyer's ground and the soft limits, solved implicitly (apply_forces)",
                        "        apply_forces(forces, engine, k)",
                        "        for _i in range(engine.userdata.shape[0]):\n"
                        "            engine2.userdata[_i] = engine.userdata[_i]\n"
                        "        for _i in range(engine.qfrc_applied.shape[0]):\n"
                        "            engine2.qfrc_applied[_i] = engine.qfrc_applied[_i]\n"
                        "        apply_forces(forces2, engine2, k)\n"),
}


def _copy_state() -> str:
    lines = []
    for name in _STATE_FIELDS:
        if name == "history":
            lines += ["        for _r in range(state.history.shape[0]):",
                      "            for _i in range(state.history.shape[1]):",
                      "                state2.history[_r, _i] = state.history[_r, _i]"]
        else:
            lines += [f"        for _i in range(state.{name}.shape[0]):",
                      f"            state2.{name}[_i] = state.{name}[_i]"]
    return "\n".join(lines) + "\n"


def compiled_loop(stage: str | None):
    """``run_steps`` compiled anew from its source, with ``stage`` called twice (``None``: as
    it is), taking the scratch structures as four more arguments."""
    src = textwrap.dedent(inspect.getsource(loop.run_steps.py_func))
    src = src[src.index("def run_steps"):]
    head = "final):"
    if head not in src:
        raise SystemExit("benchmarks/walker_stages.py: run_steps' signature changed; update me")
    src = src.replace(head, "final, state2, ctrl2, forces2, engine2):", 1)
    if stage is not None:
        _, anchor, insert = STAGES[stage]
        if src.count(anchor) != 1:
            raise SystemExit(f"benchmarks/walker_stages.py: run_steps has no single line "
                             f"{anchor.strip()!r} for stage {stage!r}; update me")
        src = src.replace(anchor, insert.replace(f"        {_COPY}\n", _copy_state()) + anchor, 1)
    name = "run_steps_" + ("base" if stage is None else stage.replace(" ", "_").replace("+", ""))
    src = src.replace("def run_steps", f"def {name}", 1)
    scope = dict(loop.__dict__)
    exec(compile(src, f"<{name}>", "exec"), scope)
    return numba.njit(cache=False, nogil=True, fastmath=set(FASTMATH), error_model="numpy",
                      _nrt=False)(scope[name])


def _bare_xml() -> str:
    from importlib import resources

    return resources.files("myotendon.walker.data").joinpath("gh2010_walker.xml").read_text()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--steps", type=int, default=4000, help="steps of walking per round")
    ap.add_argument("--stages", nargs="*", default=list(STAGES), choices=list(STAGES))
    args = ap.parse_args()
    if args.rounds < 1 or args.steps < 1:
        ap.error(f"--rounds and --steps must be >= 1, got {args.rounds}, {args.steps}")
    stages = list(dict.fromkeys(["copy"] * any(s in ("muscles", "reflex law") for s in args.stages)
                                + args.stages))
    sim = walker_simulator(dt=0.001, energy=None)
    sim.step(3000)
    if sim.status != 0:
        raise SystemExit(f"the walk to t = 3 s failed: {sim.message()}")
    snap = sim.snapshot()
    scratch = (copy_kind(sim.state), copy_kind(sim._source.kind), copy_kind(sim.forces),
               sim.engine._replace(qfrc_applied=sim.engine.qfrc_applied.copy(),
                                   userdata=sim.engine.userdata.copy()))
    bare_m = mujoco.MjModel.from_xml_string(_bare_xml())
    bare_d = mujoco.MjData(bare_m)
    qpos, qvel = sim.d.qpos.copy(), sim.d.qvel.copy()
    print(f"compiling {len(stages) + 1} copies of the loop ...", flush=True)
    loops = {"base": compiled_loop(None)} | {s: compiled_loop(s) for s in stages}

    def walk(f) -> tuple[float, str]:
        sim.restore(snap)
        with timer_off():
            t = time.thread_time()
            f(sim.engine, sim.paths, sim.muscle_model, sim.state, sim._source.kind, sim.forces,
              sim.termination, sim._no_record, sim.counters, args.steps, sim.dt, False, *scratch)
            t = time.thread_time() - t
        if sim.status != 0:
            raise SystemExit(f"the walk failed: {sim.message()}")
        return t / args.steps, hashlib.sha1(sim.d.qpos.tobytes() + sim.d.qvel.tobytes()
                                            + sim.state.l_ce.tobytes()).hexdigest()

    def bare() -> float:
        mujoco.mj_resetData(bare_m, bare_d)
        bare_d.qpos[:], bare_d.qvel[:] = qpos, qvel
        with timer_off():
            t = time.thread_time()
            loop.mj_step_n(bare_m._address, bare_d._address, args.steps)
            return (time.thread_time() - t) / args.steps

    best = {k: np.inf for k in [*loops, "bare"]}
    final = {}
    for f in loops.values():  # compile
        walk(f)
    bare()  # mj_step_n compiles on its first call: not inside a timed round
    for r in range(args.rounds):
        best["bare"] = min(best["bare"], bare())
        for name, f in loops.items():
            t, final[name] = walk(f)
            best[name] = min(best[name], t)
        print(f"\rround {r + 1}/{args.rounds}", end="", flush=True)
    print()
    us = {k: v * 1e6 for k, v in best.items()}
    print(f"bare mj_step (same body, no muscles, no contact)   {us['bare']:.3f} us")
    print(f"walker step (base)                                 {us['base']:.3f} us  "
          f"{us['base'] / us['bare']:.2f}x bare")
    print("\nmarginal cost of each stage (the step with it run twice, minus the step):")
    disturbed = []
    total = 0.0
    for name in stages:
        if name == "copy":
            continue
        ref = "copy" if name in ("muscles", "reflex law") else "base"
        cost = us[name] - us[ref]
        total += cost
        ok = final[name] == final["base"]
        if not ok:
            disturbed.append(name)
        print(f"  {name:16s} {cost:+7.3f} us   {STAGES[name][0]}"
              + ("" if ok else "   ** the second call changed the walk **"))
    print(f"  {'sum':16s} {total:+7.3f} us; the rest of the step (MuJoCo's stages, the loop): "
          f"{us['base'] - total:.3f} us")
    if disturbed:
        print(f"not valid: the second call of {', '.join(disturbed)} changed the walk",
              file=sys.stderr)
        raise SystemExit(1)


if __name__ == "__main__":
    main()
