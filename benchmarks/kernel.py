"""Cost of one muscle-step: our compiled integrators against plain C and a plain Python loop.

Scenario (the same for every method)
------------------------------------
* Muscles: the seven Geyer & Herr 2010 presets cycled to ``n`` and renamed ``m0, m1, ...``.
* ``l_mtu = l_opt + l_slack`` held; initial state the static equilibrium at ``a = 0.01``, with
  ``v_ce = 0``.
* Excitation (issue #2 step protocol): ``u = 0.01``, then ``u = 1`` from 0.1 s to 0.3 s, then
  ``u = 0.01`` again, over 0.5 s; each of the three segments is one call with a held ``u``.

Methods
-------
* ``euler`` / ``rk4`` (dt = 0.1 ms) and ``implicit`` (dt = 1 ms, and 0.1 ms for reference):
  the compiled time loop :func:`myotendon.simulate.run_chunk` called directly, recording nothing,
  so no Python overhead is measured.
* ``C euler``: ``euler_ref.c`` (the same explicit-Euler math), built at run time with
  ``gcc -O3 -shared -fPIC`` into ``benchmarks/out/`` and called through :mod:`ctypes`.
* ``Python euler``: ``python_loop.py``, the same math on scalar floats. It is slow, so it runs at
  1 muscle (the full 0.5 s) and at 100 muscles on the protocol scaled by 0.1 in time (0.05 s).

Figures are ns per muscle-step of CPU time (``time.thread_time``: every method runs on the
calling thread, and on a shared machine a thread's CPU time grows far less with the others' load
than its wall time): the median and the minimum over several repeats. Every repeat runs the
protocol enough times to last at least ``min_time``; the methods of one ``n`` are measured in
turn within each repeat, so drift in the machine's load hits them alike. The table is printed and written to ``benchmarks/out/kernel.json``.

Usage: ``python benchmarks/kernel.py`` (about 1-2 min) or ``--quick`` (n = 1 and 100, under 20 s).
"""

from __future__ import annotations

import argparse
import ctypes
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numba
import numpy as np
from numpy.typing import NDArray

from myotendon.meter import NoMeter, new_meter_state
from myotendon.integrate import SPECS
from myotendon.mtu import FORMULATIONS, equilibrium
from myotendon.params import N_FIELDS, P_L_OPT, MuscleSet
from myotendon.presets import geyer_herr_2010
from myotendon.simulate import run_chunk

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))  # python_loop.py sits beside this file; benchmarks/ is no package
import python_loop

OUT = HERE / "out"

A0 = 0.01
"""Initial activation and the low excitation of the protocol."""
PROTOCOL: tuple[tuple[float, float, float], ...] = (
    (0.0, 0.1, 0.01), (0.1, 0.3, 1.0), (0.3, 0.5, 0.01),
)
"""Segments ``(t_start, t_end, u)`` [s, s, -] of the step protocol."""
DT_FINE, DT_COARSE = 1e-4, 1e-3
"""Step sizes [s]: 0.1 ms for the explicit methods, 1 ms for the implicit one."""
PYTHON_SCALE = {1: 1.0, 100: 0.1}
"""Time scale of the protocol for the Python loop, by muscle count (it is not run at other n)."""
NEVER = 1 << 62
"""``every`` for run_chunk: no step is ever recorded."""
GH2010 = FORMULATIONS["gh2010"]

Array = NDArray[np.float64]


# --- the scenario -------------------------------------------------------------------------------


@dataclass(frozen=True)
class Scenario:
    """``n`` muscles at held ``l_mtu`` [m], from the equilibrium ``l_ce0`` [m] at ``A0``."""

    muscles: MuscleSet
    l_mtu: Array
    l_ce0: Array

    @property
    def n(self) -> int:
        return len(self.muscles)

    @property
    def p(self) -> Array:
        return self.muscles.packed


def make_scenario(n: int) -> Scenario:
    """The seven presets cycled to ``n`` muscles ``m0 ...``, at rest length, in equilibrium."""
    base = list(geyer_herr_2010())
    muscles = MuscleSet([base[i % len(base)].replace(name=f"m{i}") for i in range(n)])
    l_mtu = muscles.l_opt + muscles.l_slack
    l_ce0 = equilibrium(muscles, l_mtu, np.full(n, A0))
    return Scenario(muscles, l_mtu, l_ce0)


def segments(dt: float, scale: float = 1.0) -> list[tuple[int, int, float]]:
    """The protocol as ``(k0, n_steps, u)`` per segment at step ``dt`` [s], times x ``scale``."""
    out = []
    for t0, t1, u in PROTOCOL:
        k0, k1 = round(t0 * scale / dt), round(t1 * scale / dt)
        out.append((k0, k1 - k0, u))
    return out


# --- one runnable benchmark per method ----------------------------------------------------------


@dataclass
class Bench:
    """One method on one scenario: ``reset()`` restores the initial state, ``run()`` runs the
    protocol once (the timed part), ``l_ce()`` reads the fibre lengths [m] after it."""

    label: str
    method: str
    impl: str
    dt: float
    n: int
    muscle_steps: int
    scale: float
    reset: Callable[[], None]
    run: Callable[[], None]
    l_ce: Callable[[], Array]
    inner: int = 1
    samples_ns: list[float] = field(default_factory=list)


def _state(sc: Scenario) -> tuple[Array, Array, Array, Callable[[], None]]:
    a, l_ce, v_ce = np.empty(sc.n), np.empty(sc.n), np.empty(sc.n)

    def reset() -> None:
        a[:] = A0
        l_ce[:] = sc.l_ce0
        v_ce[:] = 0.0

    return a, l_ce, v_ce, reset


def numba_bench(sc: Scenario, method: str, dt: float, scale: float = 1.0) -> Bench:
    """``run_chunk`` over the protocol: one call per segment with a held ``u`` row, no recording."""
    spec, p = SPECS[method], sc.p
    kind = spec.kind(p, dt)
    a, l_ce, v_ce, reset_state = _state(sc)
    history = spec.history(dt, l_ce, v_ce)
    no_acc = new_meter_state(0, sc.n)

    def reset() -> None:
        reset_state()
        history[:] = spec.history(dt, l_ce, v_ce)
    l_row = np.ascontiguousarray(sc.l_mtu[None, :])
    rec = np.empty((0, sc.n))
    segs = [(k0, m, np.full((1, sc.n), u)) for k0, m, u in segments(dt, scale)]

    def run() -> None:
        for k0, m, u_row in segs:
            run_chunk(p, GH2010, kind, l_row, u_row, a, l_ce, v_ce, m, k0, NEVER,
                      rec, rec, rec, history, NoMeter(), no_acc)

    steps = sum(m for _, m, _ in segs)
    return Bench(f"{method} (numba)", method, "numba", dt, sc.n, steps * sc.n, scale,
                 reset, run, lambda: l_ce.copy())


def build_c() -> ctypes.CDLL:
    """Compile ``euler_ref.c`` with ``gcc -O3 -shared -fPIC`` into ``out/`` and load it."""
    OUT.mkdir(exist_ok=True)
    lib_path = OUT / "euler_ref.so"
    subprocess.run(["gcc", "-O3", "-shared", "-fPIC", str(HERE / "euler_ref.c"), "-o",
                    str(lib_path), "-lm"], check=True)
    lib = ctypes.CDLL(str(lib_path))
    vec = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
    lib.euler_run.argtypes = [vec, ctypes.c_size_t, ctypes.c_double, vec, vec, vec, vec, vec,
                              ctypes.c_long]
    lib.euler_run.restype = None
    return lib


def c_bench(lib: ctypes.CDLL, sc: Scenario, dt: float, scale: float = 1.0) -> Bench:
    """``euler_run`` of the C reference over the same three segments."""
    a, l_ce, v_ce, reset = _state(sc)
    p, l_mtu, n, run_c = sc.p, sc.l_mtu, sc.n, lib.euler_run
    segs = [(m, np.full(sc.n, u)) for _, m, u in segments(dt, scale)]

    def run() -> None:
        for m, u_vec in segs:
            run_c(p, n, dt, l_mtu, u_vec, a, l_ce, v_ce, m)

    steps = sum(m for m, _ in segs)
    return Bench("euler (C -O3)", "euler", "c", dt, sc.n, steps * sc.n, scale,
                 reset, run, lambda: l_ce.copy())


def python_bench(sc: Scenario, dt: float, scale: float) -> Bench:
    """The plain Python loop over the protocol scaled in time by ``scale``."""
    params = [tuple(col[:N_FIELDS]) for col in sc.p.T.tolist()]  # the fields, not derived rows
    l_mtu = sc.l_mtu.tolist()
    a, l_ce, v_ce = [A0] * sc.n, sc.l_ce0.tolist(), [0.0] * sc.n
    segs = [(m, [u] * sc.n) for _, m, u in segments(dt, scale)]

    def reset() -> None:
        a[:] = [A0] * sc.n
        l_ce[:] = sc.l_ce0.tolist()
        v_ce[:] = [0.0] * sc.n

    def run() -> None:
        for m, u_list in segs:
            python_loop.euler_run(params, dt, l_mtu, u_list, a, l_ce, v_ce, m)

    steps = sum(m for m, _ in segs)
    return Bench("euler (Python)", "euler", "python", dt, sc.n, steps * sc.n, scale,
                 reset, run, lambda: np.array(l_ce))


def benches_for(sc: Scenario, lib: ctypes.CDLL) -> list[Bench]:
    """Every method at ``sc.n`` muscles (the Python loop only where it is affordable)."""
    out = [
        numba_bench(sc, "euler", DT_FINE),
        numba_bench(sc, "rk4", DT_FINE),
        numba_bench(sc, "implicit", DT_COARSE),
        numba_bench(sc, "implicit", DT_FINE),
        numba_bench(sc, "bdf2", DT_COARSE),
        c_bench(lib, sc, DT_FINE),
    ]
    if sc.n in PYTHON_SCALE:
        out.append(python_bench(sc, DT_FINE, PYTHON_SCALE[sc.n]))
    return out


# --- timing -------------------------------------------------------------------------------------


def timed_run(b: Bench) -> float:
    """Seconds of one protocol run from the initial state (the reset is not timed)."""
    b.reset()
    t0 = time.thread_time()
    b.run()
    return time.thread_time() - t0


def calibrate(b: Bench, min_time: float) -> None:
    """Choose the runs per repeat from one run (the kernels are compiled by :func:`warm_up`).

    A run that alone lasts ``min_time`` is a full repeat, and is kept as the first sample: that
    saves a run of each slow method at large ``n``.
    """
    once = timed_run(b)
    b.inner = max(1, math.ceil(min_time / max(once, 1e-9)))
    if b.inner == 1:
        b.samples_ns.append(once / b.muscle_steps * 1e9)


def sample(b: Bench) -> None:
    """One repeat: ``b.inner`` protocol runs; appends ns per muscle-step."""
    total = sum(timed_run(b) for _ in range(b.inner))
    b.samples_ns.append(total / (b.inner * b.muscle_steps) * 1e9)


def measure(benches: list[Bench], repeats: int, min_time: float) -> None:
    """Calibrate every bench, then sample each up to ``repeats`` times, interleaved."""
    for b in benches:
        calibrate(b, min_time)
    for _ in range(repeats):
        for b in benches:
            if len(b.samples_ns) < repeats:
                sample(b)


def warm_up(lib: ctypes.CDLL) -> float:
    """Compile (or load from cache) the kernels on a small set; returns the seconds it took."""
    t0 = time.perf_counter()
    sc = make_scenario(7)
    for b in benches_for(sc, lib):
        b.reset()
        b.run()
    return time.perf_counter() - t0


# --- results ------------------------------------------------------------------------------------


def median_ns(b: Bench) -> float:
    return statistics.median(b.samples_ns)


def min_ns(b: Bench) -> float:
    return min(b.samples_ns)


def find(benches: list[Bench], label: str, dt: float, n: int) -> Bench | None:
    for b in benches:
        if b.label == label and b.dt == dt and b.n == n:
            return b
    return None


def l_ce_error(sc: Scenario, x: Array, y: Array) -> float:
    """Largest ``|x - y| / l_opt`` over the muscles."""
    return float(np.max(np.abs(x - y) / sc.p[P_L_OPT]))


def agreement(sc: Scenario, benches: list[Bench]) -> dict[str, float]:
    """Final fibre lengths of C and Python against our Euler on the same protocol [l_opt]."""
    ours = find(benches, "euler (numba)", DT_FINE, sc.n)
    c = find(benches, "euler (C -O3)", DT_FINE, sc.n)
    out = {"c_vs_numba_euler": l_ce_error(sc, c.l_ce(), ours.l_ce())}
    py = find(benches, "euler (Python)", DT_FINE, sc.n)
    if py is not None:
        ref = numba_bench(sc, "euler", DT_FINE, py.scale)
        ref.reset()
        ref.run()
        out["python_vs_numba_euler"] = l_ce_error(sc, py.l_ce(), ref.l_ce())
    return out


def ratio(num: Bench | None, den: Bench | None) -> dict[str, float] | None:
    """``num / den`` of the medians and of the minima."""
    if num is None or den is None:
        return None
    return {"median": median_ns(num) / median_ns(den), "min": min_ns(num) / min_ns(den)}


def ratios(benches: list[Bench], n_list: list[int]) -> dict[str, dict[int, dict[str, float]]]:
    """The issue's ratios by muscle count (see ``RATIO_TEXT``)."""
    out: dict[str, dict[int, dict[str, float]]] = {key: {} for key in RATIO_TEXT}
    for n in n_list:
        eu = find(benches, "euler (numba)", DT_FINE, n)
        c = find(benches, "euler (C -O3)", DT_FINE, n)
        imp = find(benches, "implicit (numba)", DT_COARSE, n)
        py = python_for(benches, n)
        pairs = {"numba_euler_over_c": ratio(eu, c), "implicit_1ms_over_c_euler": ratio(imp, c),
                 "python_over_c_euler": ratio(py, c), "python_over_numba_euler": ratio(py, eu)}
        for key, value in pairs.items():
            if value is not None:
                if key.startswith("python") and py.n != n:
                    value["python_n"] = py.n
                out[key][n] = value
    return out


def python_for(benches: list[Bench], n: int) -> Bench | None:
    """The Python loop at ``n`` muscles, else at the largest ``n`` below that it ran at: its cost
    per muscle-step is about the same at any ``n`` (nothing is vectorized)."""
    runs = [b for b in benches if b.impl == "python" and b.n <= n]
    return max(runs, key=lambda b: b.n, default=None)


RATIO_TEXT = {
    "numba_euler_over_c": ("our euler / C euler, per muscle-step", "<= 1.25 at n = 10000"),
    "implicit_1ms_over_c_euler": ("implicit@1ms / C euler@0.1ms, per muscle-step", "<= 6"),
    "python_over_c_euler": ("C euler speed-up over Python", ">= 100"),
    "python_over_numba_euler": ("numba euler speed-up over Python", ">= 100"),
}


def wall_per_sim_second(benches: list[Bench], n_list: list[int]) -> dict[int, dict[str, float]]:
    """Wall seconds per simulated second (medians): C euler at 0.1 ms, our implicit at 1 ms."""
    out = {}
    for n in n_list:
        c = find(benches, "euler (C -O3)", DT_FINE, n)
        imp = find(benches, "implicit (numba)", DT_COARSE, n)
        out[n] = {"c_euler_0.1ms": median_ns(c) * 1e-9 * n / DT_FINE,
                  "implicit_1ms": median_ns(imp) * 1e-9 * n / DT_COARSE}
    return out


# --- environment --------------------------------------------------------------------------------


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def gcc_version() -> str:
    out = subprocess.run(["gcc", "--version"], capture_output=True, text=True, check=True)
    return out.stdout.splitlines()[0]


def environment() -> dict[str, object]:
    return {
        "cpu": cpu_model(), "cpus": os.cpu_count(), "load_average": list(os.getloadavg()),
        "python": platform.python_version(), "numba": numba.__version__, "numpy": np.__version__,
        "gcc": gcc_version(), "platform": platform.platform(),
    }


# --- output -------------------------------------------------------------------------------------


ROWS: tuple[tuple[str, float], ...] = (
    ("euler (numba)", DT_FINE), ("rk4 (numba)", DT_FINE), ("implicit (numba)", DT_COARSE),
    ("implicit (numba)", DT_FINE), ("bdf2 (numba)", DT_COARSE), ("euler (C -O3)", DT_FINE),
    ("euler (Python)", DT_FINE),
)


def fmt_ns(b: Bench | None) -> str:
    if b is None:
        return "-"
    return f"{median_ns(b):.1f} ({min_ns(b):.1f})"


def fmt_ratio(r: dict[str, float] | None) -> str:
    if r is None:
        return "-"
    return f"{r['median']:.2f} ({r['min']:.2f})" + ("*" if "python_n" in r else "")


def print_header(env: dict[str, object], repeats: int, min_time: float, warm_s: float) -> None:
    print("myotendon kernel benchmark: ns per muscle-step (benchmarks/kernel.py)")
    print(f"CPU      {env['cpu']} x {env['cpus']}   load average {env['load_average'][0]:.2f}")
    print(f"Python   {env['python']}   Numba {env['numba']}   NumPy {env['numpy']}")
    print(f"gcc      {env['gcc']}   (C built with gcc -O3 -shared -fPIC)")
    print(f"Scenario 7 presets cycled to n, l_mtu = l_opt + l_slack held, equilibrium at a = {A0};"
          f" u = {A0} / 1 from 0.1 s to 0.3 s / {A0}, 0.5 s")
    print(f"Method   median (min) of {repeats} repeats, each >= {min_time:.2f} s of CPU time;"
          f" warm-up {warm_s:.1f} s")


def print_table(benches: list[Bench], n_list: list[int], repeats: int) -> None:
    width = 18
    print(f"\nns per muscle-step, median (min) of {repeats} repeats")
    print(f"{'method':<18}{'dt':>8}" + "".join(f"{'n = ' + str(n):>{width}}" for n in n_list))
    for label, dt in ROWS:
        cells = "".join(f"{fmt_ns(find(benches, label, dt, n)):>{width}}" for n in n_list)
        print(f"{label:<18}{dt * 1e3:>5.1f} ms" + cells)
    scales = ", ".join(f"n = {n}: {s * 0.5:g} s" for n, s in PYTHON_SCALE.items() if n in n_list)
    print(f"(Python loop: protocol scaled in time; simulated {scales}; all others 0.5 s)")


def print_ratios(rat: dict, wall: dict, agree: dict, n_list: list[int]) -> None:
    width = 18
    print("\nratios, median (min)")
    print(f"{'':<50}" + "".join(f"{'n = ' + str(n):>{width}}" for n in n_list) + "   target")
    for key, (text, target) in RATIO_TEXT.items():
        cells = "".join(f"{fmt_ratio(rat[key].get(n)):>{width}}" for n in n_list)
        print(f"{text:<50}{cells}   {target}")
    if any("python_n" in r for r in rat["python_over_c_euler"].values()):
        print("* against the Python loop at the largest n it ran at (its cost per muscle-step is"
              " about the same at any n)")
    print("\nCPU seconds per simulated second (medians)")
    rows = (("c_euler_0.1ms", "C euler @ 0.1 ms"), ("implicit_1ms", "our implicit @ 1 ms"))
    for key, text in rows:
        cells = "".join(f"{wall[n][key]:>{width}.3g}" for n in n_list)
        print(f"{text:<50}{cells}")
    print("\nagreement of final l_ce with our euler, max |diff| / l_opt")
    for key, text in (("c_vs_numba_euler", "C euler"), ("python_vs_numba_euler", "Python euler")):
        cells = "".join(f"{agree[n][key]:>{width}.1e}" if key in agree[n] else f"{'-':>{width}}"
                        for n in n_list)
        print(f"{text:<50}{cells}")


def to_json(b: Bench) -> dict[str, object]:
    return {"label": b.label, "impl": b.impl, "method": b.method, "dt": b.dt, "n": b.n,
            "protocol_scale": b.scale, "muscle_steps_per_run": b.muscle_steps,
            "runs_per_repeat": b.inner, "median_ns": median_ns(b), "min_ns": min_ns(b),
            "samples_ns": b.samples_ns}


def write_json(path: Path, env: dict, config: dict, benches: list[Bench], rat: dict, wall: dict,
               agree: dict) -> None:
    doc = {"environment": env, "config": config, "results": [to_json(b) for b in benches],
           "ratios": rat, "wall_s_per_simulated_s": wall, "agreement_l_opt": agree}
    path.parent.mkdir(exist_ok=True)
    path.write_text(json.dumps(doc, indent=2) + "\n")


# --- main ---------------------------------------------------------------------------------------


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="n = 1 and 100 only, 3 short repeats (under 20 s)")
    ap.add_argument("--repeats", type=int, default=None,
                    help="repeats per measurement (default 5; 3 with --quick)")
    ap.add_argument("--out", type=Path, default=OUT / "kernel.json", help="JSON output path")
    return ap.parse_args(argv)


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    n_list = [1, 100] if args.quick else [1, 100, 10_000]
    repeats = args.repeats or (3 if args.quick else 5)
    min_time = 0.05 if args.quick else 0.2
    env = environment()
    lib = build_c()
    warm_s = warm_up(lib)
    print_header(env, repeats, min_time, warm_s)

    benches: list[Bench] = []
    agree: dict[int, dict[str, float]] = {}
    for n in n_list:
        sc = make_scenario(n)
        group = benches_for(sc, lib)
        measure(group, repeats, min_time)
        agree[n] = agreement(sc, group)
        benches += group

    rat, wall = ratios(benches, n_list), wall_per_sim_second(benches, n_list)
    print_table(benches, n_list, repeats)
    print_ratios(rat, wall, agree, n_list)
    env["load_average_end"] = list(os.getloadavg())
    config = {"n_list": n_list, "repeats": repeats, "min_time_s": min_time, "protocol": PROTOCOL,
              "dt_fine": DT_FINE, "dt_coarse": DT_COARSE, "a0": A0, "quick": args.quick}
    write_json(args.out, env, config, benches, rat, wall, agree)
    print(f"\nwrote {args.out}")


if __name__ == "__main__":
    main()
