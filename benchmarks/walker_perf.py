"""Where the walker's step goes, by sampling: MuJoCo's functions, our compiled loop, the C maths
library, side by side with a bare ``mj_step`` of the same body (issue #15).

    .venv/bin/python benchmarks/walker_perf.py [--rounds 300] [--steps 4000]

Runs itself under Linux ``perf record`` (sampling the program counter; nothing is added to the
code that runs), in two windows of the same process: the walker's compiled loop (2006 gains, dt
1 ms, from t = 3 s of a walk, the energy meter off) and a bare ``mj_step`` of the walker's body
(no muscles, no contact), each ``--rounds`` times ``--steps`` steps. It prints each window's CPU
time per step (``time.thread_time``) split by where the samples fell: MuJoCo's functions (the
largest by name), the code Numba compiled (every stage of ours: reflexes, lever paths, the 14
muscles' implicit step, tensions, ground and limits; it is one function after inlining), the C
maths library (``sin``/``cos`` of the lever paths and of MuJoCo's kinematics) and the C library
(``memset``/``memcpy``). Unlike benchmarks/walker.py's timestamps between stages, sampling does
not change the compiled code, so the parts add up to the whole step.

Needs ``perf`` (``linux-tools``) and permission to use it (``perf_event_paranoid`` <= 2 for one's
own processes); without it the script says so and exits with status 0. A recording that
fails (no permission, or the walk itself failing) is reported and exits with status 1.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

MUJOCO_SHOWN = 12
"""MuJoCo functions listed by name per window; the rest are summed."""


def _child(rounds: int, steps: int, out: Path) -> None:
    import mujoco

    from myotendon.mujoco._capi import timer_off
    from myotendon.mujoco.loop import mj_step_n, run_steps
    from myotendon.walker.build import walker_simulator

    sim = walker_simulator(dt=0.001, energy=None)
    sim.step(3000)
    assert sim.status == 0, sim.message()
    snap = sim.snapshot()
    bare_m = mujoco.MjModel.from_xml_string(_xml())
    bare_d = mujoco.MjData(bare_m)

    def walker_round() -> float:
        sim.restore(snap)
        with timer_off():
            t = time.thread_time()
            run_steps(sim.engine, sim.paths, sim.muscle_model, sim.state, sim._source.kind,
                      sim.forces, sim.termination, sim._no_record, sim.counters, steps, sim.dt,
                      False)
            t = time.thread_time() - t
        assert sim.status == 0, sim.message()
        return t

    def bare_round() -> float:
        mujoco.mj_resetData(bare_m, bare_d)
        bare_d.qpos[:] = snap_qpos
        bare_d.qvel[:] = snap_qvel
        with timer_off():
            t = time.thread_time()
            mj_step_n(bare_m._address, bare_d._address, steps)
            return time.thread_time() - t

    sim.restore(snap)
    snap_qpos, snap_qvel = sim.d.qpos.copy(), sim.d.qvel.copy()
    walker_round(), bare_round()  # compiled and warm
    windows = {}
    for name, one in (("walker", walker_round), ("bare", bare_round)):
        t0 = time.clock_gettime(time.CLOCK_MONOTONIC)
        cpu = sum(one() for _ in range(rounds))
        t1 = time.clock_gettime(time.CLOCK_MONOTONIC)
        windows[name] = {"t0": t0, "t1": t1, "us_per_step": cpu / (rounds * steps) * 1e6}
    out.write_text(json.dumps(windows))


def _xml() -> str:
    from importlib import resources

    return resources.files("myotendon.walker.data").joinpath("gh2010_walker.xml").read_text()


_LINE = re.compile(r"^\s*([\d.]+)%\s+(\S+(?: tid \d+)?)\s+\[\.\]\s+(.+?)\s*$")


def _shares(data: Path, t0: float, t1: float) -> list[tuple[float, str, str]]:
    """``(percent, dso, symbol)`` of the samples taken between ``t0`` and ``t1`` [s]."""
    report = subprocess.run(
        ["perf", "report", "-i", str(data), "--time", f"{t0:.6f},{t1:.6f}", "--no-children",
         "--sort", "dso,sym", "--stdio", "-q"], capture_output=True, text=True, check=True).stdout
    rows = []
    for line in report.splitlines():
        m = _LINE.match(line)
        if m:
            rows.append((float(m.group(1)), m.group(2), m.group(3)))
    return rows


def _group(dso: str) -> str:
    if dso.startswith("libmujoco"):
        return "MuJoCo"
    if dso.startswith("[JIT]"):
        return "our compiled loop (Numba)"
    if dso.startswith("libm.") or dso.startswith("libm-"):
        return "C maths library (sin, cos)"
    if dso.startswith("libc.") or dso.startswith("libc-"):
        return "C library (memset, memcpy)"
    return "other (Python, kernel)"


def _print_window(name: str, us: float, rows: list[tuple[float, str, str]]) -> None:
    total = sum(r[0] for r in rows) or 1.0
    groups: dict[str, float] = defaultdict(float)
    mujoco_fns: dict[str, float] = defaultdict(float)
    for pct, dso, sym in rows:
        share = pct / total
        groups[_group(dso)] += share
        if _group(dso) == "MuJoCo":
            mujoco_fns[sym.split(".llvm.")[0]] += share
    print(f"\n{name}: {us:.3f} us/step of CPU time")
    for g, share in sorted(groups.items(), key=lambda kv: -kv[1]):
        print(f"  {g:40s} {share * us:7.3f} us  {100 * share:5.1f} %")
    fns = sorted(mujoco_fns.items(), key=lambda kv: -kv[1])
    shown = fns[:MUJOCO_SHOWN]
    print("  MuJoCo by function:")
    for fn, share in shown:
        print(f"    {fn:38s} {share * us:7.3f} us")
    rest = sum(s for _, s in fns[MUJOCO_SHOWN:])
    print(f"    {'(the rest)':38s} {rest * us:7.3f} us")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=300)
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--child", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.rounds < 1 or args.steps < 1:
        ap.error(f"--rounds and --steps must be >= 1, got {args.rounds}, {args.steps}")
    if args.child is not None:
        _child(args.rounds, args.steps, args.child)
        return
    if shutil.which("perf") is None:
        print("walker_perf: Linux perf is not installed here; nothing measured")
        return
    with tempfile.TemporaryDirectory(prefix="walker_perf_") as tmp:
        data, windows = Path(tmp) / "perf.data", Path(tmp) / "windows.json"
        cmd = ["perf", "record", "-k", "mono", "-F", "2000", "-o", str(data), "--",
               sys.executable, __file__, "--rounds", str(args.rounds), "--steps",
               str(args.steps), "--child", str(windows)]
        run = subprocess.run(cmd, capture_output=True, text=True)
        if run.returncode != 0 or not windows.exists():
            tail = "\n".join(run.stderr.strip().splitlines()[-5:])
            print(f"walker_perf: perf record failed (exit {run.returncode}); nothing measured\n"
                  f"{tail}", file=sys.stderr)
            sys.exit(1)
        w = json.loads(windows.read_text())
        print(f"walker (2006 gains, dt 1 ms, from t = 3 s, no energy meter) and a bare mj_step of "
              f"its body, {args.rounds} x {args.steps} steps each, sampled at 2 kHz by perf")
        for name, label in (("walker", "walker, whole compiled step"),
                            ("bare", "bare mj_step (same body, no muscles, no contact)")):
            _print_window(label, w[name]["us_per_step"], _shares(data, w[name]["t0"],
                                                                  w[name]["t1"]))
        print(f"\nwalker / bare mj_step: {w['walker']['us_per_step'] / w['bare']['us_per_step']:.2f}"
              f" (target <= 1.5)")


if __name__ == "__main__":
    main()
