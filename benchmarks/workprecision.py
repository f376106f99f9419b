"""Work-precision of coupled runs: error against CPU time per simulated second, ours and OpenSim's.

Scenes (benchmarks/coupled.py's hanging mass, n = 1, 10, 100 copies side by side, no slider
range): ``constant`` -- excitation 0.3 held from t = 0; ``square`` -- a 2 Hz square wave, 0.8 on
[0, 0.25), 0.05 on [0.25, 0.5), ... Every muscle starts in static equilibrium at its first
excitation. Error: the largest |slider position - reference| of copy 0 over the samples every
10 ms of 1 s, against each engine's own tight reference (ours: the continuous coupled system by
SciPy's DOP853 at rtol = atol = 1e-13, myotendon.mujoco.coupled.coupled_reference; OpenSim:
Runge-Kutta-Merson at accuracy 1e-11), the copies being identical. Both engines stop at every
sample time (OpenSim's Manager.integrate to each sample; ours t_eval), so both have a step of at
most 10 ms and both meet the square wave's switches exactly.

Methods: ours ``ars443``, ``ark436`` and ``ark548`` (the error-controlled third-, fourth- and
fifth-order methods, rtol 1e-2 ... 1e-10, atol = rtol / 100) and the fixed-step loop
(``implicit``, dt 1 ms ... 10 us); OpenSim 4.6 (Millard2012 muscles, run in their own process
by opensim_scene.py): Runge-Kutta-Merson, -Feldberg,
and RungeKutta3 at accuracy 1e-2 ... 1e-9. Time: the whole call per simulated second (ours:
simulate() including its set-up; OpenSim: Manager.integrate), as CPU time of the calling thread
(time.thread_time; both engines integrate on that one thread), the fastest of --repeats runs
(while their wall total stays under 5 s, OpenSim's 10 s; ours in rounds over all our points of
a scene, so that a spell of load does not cover all of a point's runs); wall time is recorded too
(--clock wall compares it). The machine is shared and its load swings: wall time there runs
2-5x the CPU time, unevenly between the two engines' processes, so CPU time is the default.
An integrator's sweep stops once its error is below a tenth of the smallest level.

Cost ratio at an error level: the cheapest OpenSim integrator's time over ours (a table for
each of our methods and one for the cheapest of them at each level), each read off
its front by log-log interpolation between measured points (a level outside a front's measured
range is reported as not reached).

    python benchmarks/workprecision.py [--repeats 3] [--quick] [--clock cpu|wall]

prints the ratios, writes benchmarks/out/workprecision.json and docs/images/workprecision.png.
OpenSim's runs are cached in benchmarks/out/workprecision_opensim.json (--fresh reruns them;
--opensim-only fills the cache and stops, since OpenSim's runs are the slow part: about
20 min of CPU time at n = 100).

``--end-only``: no stops on the way for either engine (one call to 1 s; OpenSim's
Manager.integrate(1.0), ours t_eval=[1.0]), the error at t = 1 s only; OpenSim then pays no
per-call cost of stopping every 10 ms (about 0.7-0.9 ms a call measured here), and neither
engine's step is capped. Writes workprecision_end.json/png, caches in
workprecision_end_opensim.json.
"""

from __future__ import annotations

import argparse
import gc
import json
import platform
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import myotendon  # noqa: E402
import myotendon.mujoco as mm  # noqa: E402
from myotendon.mujoco.coupled import Excitation, coupled_reference  # noqa: E402

from coupled import muscle_table, opensim, scene_xml  # noqa: E402

SCENES = ("constant", "square")
SIZES = (1, 10, 100)
LEVELS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7)
SAMPLE = 0.01
DURATION = 1.0
OPENSIM_METHODS = ("rkmerson", "rkfeldberg", "rk3")
OPENSIM_ACCURACY = (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9)
OURS_METHODS = ("ars443", "ark436", "ark548")
OURS_RTOL = (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)
FIXED_DT = (1e-3, 2e-4, 1e-4, 2e-5, 1e-5)


def excitation(scene: str, n: int):
    """The scene's excitation as a function of time (for the reference)."""
    if scene == "constant":
        return 0.3
    return lambda t: np.full(n, 0.8 if (t % 0.5) < 0.25 else 0.05)


def timed_excitation(scene: str, n: int, dt: float | None = None):
    """The same excitation built before the clock starts, as OpenSim's function is: for
    ars443 the piecewise-constant form (its switch times and values), for the fixed-step loop
    the table at its step times (a Python callable would be asked at every 1 ms grid point
    inside the timed call)."""
    if scene == "constant":
        return 0.3
    if dt is None:
        half = np.arange(0, int(DURATION / 0.25) + 1)
        return Excitation(breaks=half * 0.25,
                          rows=np.where((half % 2 == 0)[:, None], 0.8, 0.05) * np.ones((1, n)))
    f = excitation(scene, n)
    return np.array([f(k * dt) for k in range(round(DURATION / dt) + 1)])


def front_cost(points: list[tuple[float, float]], level: float) -> float:
    """Time at error ``level`` on a front of (error, time) points: the cheapest measured
    point reaching an error at or below the level, refined by log-log interpolation with the
    next looser point; NaN where no point reaches it."""
    pts = sorted((e, w) for e, w in points if np.isfinite(e) and e > 0)
    if not pts:
        return float("nan")
    best = float("nan")
    for (e1, w1), (e2, w2) in zip(pts, pts[1:]):  # e1 <= e2
        if e1 <= level <= e2 and e2 > e1:
            f = (np.log(level) - np.log(e1)) / (np.log(e2) - np.log(e1))
            w = float(np.exp(np.log(w1) + f * (np.log(w2) - np.log(w1))))
            best = w if not np.isfinite(best) else min(best, w)
    for e, w in pts:
        if e <= level:
            best = w if not np.isfinite(best) else min(best, w)
    return best


def _cheapest(fronts: list[list[tuple[float, float]]], level: float) -> float:
    """The smallest :func:`front_cost` of several fronts at ``level`` (NaN if none reaches it)."""
    costs = [front_cost(pts, level) for pts in fronts]
    return min(costs, key=lambda w: w if np.isfinite(w) else np.inf, default=np.nan)


def ours_runs(model, scene: str, n: int, ref_q, repeats: int, quick: bool,
              end_only: bool = False) -> dict:
    """Our points of one scene and size, in rounds: each round times every point once, so a
    point's repeats are spread over the whole sweep and a spell of load on the shared machine
    does not cover them all; a point is left out of later rounds once its runs add up to 5 s
    of wall time. A point whose runs are short (under 50 ms) runs once untimed just before,
    so it is timed warm, as a point repeated back to back is. Times are each point's fastest
    run."""
    grid = (np.array([DURATION]) if end_only
            else np.arange(0, round(DURATION / SAMPLE) + 1) * SAMPLE)
    exc = timed_excitation(scene, n)
    points = [(method, {"rtol": rtol}) for method in OURS_METHODS
              for rtol in (OURS_RTOL[::2] if quick else OURS_RTOL)]
    points += [("implicit", {"dt": dt}) for dt in (FIXED_DT[::2] if quick else FIXED_DT)]
    tables = {dt: timed_excitation(scene, n, dt) for dt in FIXED_DT}
    walls: list[list[float]] = [[] for _ in points]
    cpus: list[list[float]] = [[] for _ in points]
    results: list = [None] * len(points)
    def run(method, key):
        if method == "implicit":
            every = round((DURATION if end_only else SAMPLE) / key["dt"])
            return model.simulate(DURATION, tables[key["dt"]], dt=key["dt"], every=every,
                                  moment_arms=False)
        return model.simulate(DURATION, exc, method=method, rtol=key["rtol"],
                              atol=key["rtol"] / 100, t_eval=grid)

    # no garbage collection inside a timed run (the fixed-step runs leave much of it)
    gc.collect()
    gc.disable()
    try:
        for _ in range(repeats):
            for j, (method, key) in enumerate(points):
                if walls[j] and sum(walls[j]) >= 5.0:
                    continue
                if not walls[j] or min(walls[j]) < 0.05:
                    # a short run is timed warm (its data in cache) like the runs of a point
                    # repeated back to back, not after another point's long run
                    run(method, key)
                t0, c0 = time.perf_counter(), time.thread_time()
                res = run(method, key)
                cpus[j].append(time.thread_time() - c0)
                walls[j].append(time.perf_counter() - t0)
                results[j] = res
            gc.collect()
    finally:
        gc.enable()
    out: dict = {method: [] for method in (*OURS_METHODS, "implicit")}
    for j, (method, key) in enumerate(points):
        res = results[j]
        if method == "implicit":
            on_grid = np.isin(np.round(res.t / SAMPLE, 9), np.round(grid / SAMPLE, 9))
            q = res.qpos[on_grid, 0]
        else:
            q = res.qpos[:, 0]
        err = float(abs(q[-1] - ref_q[-1]) if end_only else np.max(np.abs(q - ref_q)))
        point = {**key, "err_m": err, "wall_per_sim_s": float(np.min(walls[j])) / DURATION,
                 "cpu_per_sim_s": float(np.min(cpus[j])) / DURATION}
        if method != "implicit":
            point["counters"] = res.counters
        out[method].append(point)
    return out


def opensim_runs(scene: str, n: int, cache: dict, fresh: bool, quick: bool,
                 repeats: int, end_only: bool = False) -> dict:
    key = f"end:{scene}/{n}" if end_only else f"{scene}/{n}"
    if key in cache and not (fresh is True or (fresh and n in fresh)):
        return cache[key]
    args = ["--excitation", scene, "--duration", str(DURATION), "--sample", str(SAMPLE)]
    ref = cache.get(f"{scene}/ref")
    if ref is None or (fresh is True and not end_only):
        ref = opensim(["--n", "1", "--integrator", "rkmerson", "--accuracy", "1e-11", *args])
        if "error" in ref:
            return {"error": ref["error"]}
        cache[f"{scene}/ref"] = ref
    q_ref = np.array(ref["q"])
    out: dict = {}
    accs = OPENSIM_ACCURACY[1::2] if quick else OPENSIM_ACCURACY
    for method in OPENSIM_METHODS:
        out[method] = []
        for acc in accs:
            r = opensim(["--n", str(n), "--integrator", method, "--accuracy", str(acc),
                         "--repeats", str(repeats), "--max-wall", "10",
                         *(args[:-2] if end_only else args)])
            if "error" in r:
                out[method].append({"accuracy": acc, "error": r["error"]})
                continue
            err = float(abs(r["q"][-1] - q_ref[-1]) if end_only
                        else np.max(np.abs(np.array(r["q"]) - q_ref)))
            out[method].append({"accuracy": acc, "err_m": err, "wall_per_sim_s": r["wall_s"]
                                / DURATION, "cpu_per_sim_s": r["cpu_s"] / DURATION})
            print(f"  OpenSim {scene} n={n} {method} acc {acc:g}: err {err:.2e} m, "
                  f"{r['wall_s'] / DURATION * 1e3:.1f} ms/s wall, "
                  f"{r['cpu_s'] / DURATION * 1e3:.1f} ms/s CPU", flush=True)
            if r["wall_s"] > 60 or err < LEVELS[-1] / 10:  # tighter ones cost more, tell less
                break
    cache[key] = out
    return out


def figure(results: dict, path: Path, sizes: tuple[int, ...], end_only: bool,
           clock: str = "cpu") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(sizes), figsize=(4.4 * len(sizes), 7.5), sharex=True,
                             sharey=True, squeeze=False)
    styles = {"ars443": ("C0", "o-", "ours: ars443 (adaptive, 3rd order)"),
              "ark436": ("C9", "*-", "ours: ark436 (adaptive, 4th order)"),
              "ark548": ("C5", "P-", "ours: ark548 (adaptive, 5th order)"),
              "implicit": ("C0", "s:", "ours: fixed-step implicit"),
              "rkmerson": ("C3", "^-", "OpenSim RK-Merson"),
              "rkfeldberg": ("C1", "v-", "OpenSim RK-Feldberg"),
              "rk3": ("C2", "d-", "OpenSim RK3"),
              "semiexpliciteuler2": ("C4", "x-", "OpenSim SemiExplicitEuler2")}
    for r, scene in enumerate(SCENES):
        for c, n in enumerate(sizes):
            ax = axes[r, c]
            row = results[scene][str(n)]
            for name, runs in [*row["ours"].items(), *row.get("opensim", {}).items()]:
                if not isinstance(runs, list):
                    continue
                pts = [(p[f"{clock}_per_sim_s"] * 1e3, p["err_m"]) for p in runs
                       if "err_m" in p and f"{clock}_per_sim_s" in p]
                if not pts:
                    continue
                color, fmt, label = styles[name]
                x, y = zip(*pts)
                ax.loglog(x, y, fmt, color=color, label=label, ms=4,
                          alpha=1.0 if name in (*OURS_METHODS, "rkmerson") else 0.6)
            for lv in LEVELS:
                ax.axhline(lv, color="0.85", lw=0.6, zorder=0)
            ax.set_title(f"{scene} excitation, n = {n}")
            if r == 1:
                ax.set_xlabel(f"{'CPU' if clock == 'cpu' else 'wall'} time per simulated "
                              f"second [ms]")
            if c == 0:
                ax.set_ylabel("|slider error at 1 s| [m]" if end_only
                              else "max |slider error| over 1 s [m]")
    axes[0, 0].legend(fontsize=7, loc="lower left")
    how = ("one call to 1 s, error at the end" if end_only
           else "stopping every 10 ms, largest error at those times")
    fig.suptitle(f"Work-precision on the hanging-mass scene ({how}; benchmarks/workprecision.py)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--quick", action="store_true", help="fewer points, 1 repeat")
    parser.add_argument("--fresh", action="store_true", help="rerun OpenSim (no cache)")
    parser.add_argument("--fresh-sizes", default="",
                        help="rerun OpenSim for these sizes only, e.g. 1 (the others cached)")
    parser.add_argument("--sizes", default="1,10,100")
    parser.add_argument("--end-only", action="store_true",
                        help="no stops on the way: one call to 1 s each, error at t = 1 s only")
    parser.add_argument("--clock", choices=("cpu", "wall"), default="cpu",
                        help="time compared: CPU time of the integrating thread (default; "
                             "robust to the machine's load) or wall time")
    parser.add_argument("--opensim-only", action="store_true",
                        help="only fill OpenSim's cache (its runs are the slow part)")
    args = parser.parse_args(argv)
    if args.quick:
        args.repeats = 1
    sizes = tuple(int(s) for s in args.sizes.split(","))
    if args.fresh_sizes and not args.fresh:
        args.fresh = tuple(int(s) for s in args.fresh_sizes.split(","))
    out_dir = HERE / "out"
    out_dir.mkdir(exist_ok=True)
    cache_path = out_dir / ("workprecision_end_opensim.json" if args.end_only
                            else "workprecision_opensim.json")
    cache = json.loads(cache_path.read_text()) if cache_path.exists() else {}
    grid = np.arange(0, round(DURATION / SAMPLE) + 1) * SAMPLE
    if args.opensim_only:
        for scene in SCENES:
            for n in sizes:
                opensim_runs(scene, n, cache, args.fresh, args.quick, args.repeats,
                             args.end_only)
                cache_path.write_text(json.dumps(cache, indent=1) + "\n")
        print(f"wrote {cache_path}")
        return 0
    results: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        for scene in SCENES:
            results[scene] = {}
            ref_model = None
            for n in sizes:
                xml = Path(tmp) / f"masses{n}.xml"
                xml.write_text(scene_xml(n, ""))
                model = mm.load(xml, muscles=muscle_table(n))
                if ref_model is None:
                    xml1 = Path(tmp) / "masses1.xml"
                    xml1.write_text(scene_xml(1, ""))
                    ref_model = mm.load(xml1, muscles=muscle_table(1))
                    t0 = time.perf_counter()
                    ref = coupled_reference(ref_model, DURATION, excitation(scene, 1),
                                            t_eval=grid)
                    ref_q = ref.qpos[:, 0]
                    print(f"{scene}: our reference (DOP853, rtol 1e-13) in "
                          f"{time.perf_counter() - t0:.1f} s", flush=True)
                # compile every path before any clock starts
                for method in OURS_METHODS:
                    model.simulate(0.01, timed_excitation(scene, n), method=method)
                warm = timed_excitation(scene, n, FIXED_DT[0])
                model.simulate(0.01, warm[:11] if np.ndim(warm) else warm, dt=FIXED_DT[0],
                               every=10, moment_arms=False)
                ours = ours_runs(model, scene, n, ref_q, args.repeats, args.quick,
                                 args.end_only)
                for method in OURS_METHODS:
                    for p in ours[method]:
                        print(f"  ours {scene} n={n} {method} rtol {p['rtol']:g}: err "
                              f"{p['err_m']:.2e} m, {p['wall_per_sim_s'] * 1e3:.2f} ms/s wall, "
                              f"{p['cpu_per_sim_s'] * 1e3:.2f} ms/s CPU, {p['counters']}",
                              flush=True)
                osr = opensim_runs(scene, n, cache, args.fresh, args.quick, args.repeats,
                                   args.end_only)
                cache_path.write_text(json.dumps(cache, indent=1) + "\n")
                results[scene][str(n)] = {"ours": ours, "opensim": osr}
    ratios: dict = {}
    key = f"{args.clock}_per_sim_s"
    for ours_name in (*OURS_METHODS, "best"):
        label = ("the cheapest of ours at each level" if ours_name == "best" else ours_name)
        print(f"\ncost ratio = {args.clock} time of OpenSim's cheapest integrator / ours "
              f"({label}) at each error level (target >= 10); '-' = a front does not reach "
              "the level")
        print(f"{'scene':>9} {'n':>4} " + " ".join(f"{lv:>9.0e}" for lv in LEVELS))
        for scene in SCENES:
            for n in sizes:
                row = results[scene][str(n)]
                names = OURS_METHODS if ours_name == "best" else (ours_name,)
                os_runs = row["opensim"] if "error" not in row["opensim"] else {}
                cells = []
                for lv in LEVELS:
                    w_ours = _cheapest([[(p["err_m"], p[key]) for p in row["ours"][m]]
                                        for m in names], lv)
                    w_os = _cheapest([[(p["err_m"], p[key]) for p in runs
                                       if "err_m" in p and key in p]
                                      for runs in os_runs.values()], lv)
                    ratio = (w_os / w_ours if np.isfinite(w_os) and np.isfinite(w_ours)
                             else np.nan)
                    ratios.setdefault(ours_name, {}).setdefault(scene, {}).setdefault(
                        str(n), {})[f"{lv:.0e}"] = {
                        "ratio": ratio, "clock": args.clock, "ours_ms_per_s": w_ours * 1e3,
                        "opensim_best_ms_per_s": w_os * 1e3}
                    cells.append(f"{ratio:9.1f}" if np.isfinite(ratio) else f"{'-':>9}")
                print(f"{scene:>9} {n:>4} " + " ".join(cells))
    tag = "_end" if args.end_only else ""
    img = HERE.parent / "docs" / "images" / f"workprecision{tag}.png"
    figure(results, img, sizes, args.end_only, args.clock)
    doc = {"scenes": SCENES, "sizes": sizes, "levels": LEVELS, "results": results,
           "ratios": ratios, "versions": {"myotendon": myotendon.__version__,
                                          "mujoco": mujoco.__version__,
                                          "python": platform.python_version()},
           "command": " ".join([Path(sys.executable).name, *sys.argv])}
    (out_dir / f"workprecision{tag}.json").write_text(json.dumps(doc, indent=1, default=str)
                                                      + "\n")
    print(f"wrote {out_dir / f'workprecision{tag}.json'} and {img}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
