"""Does the walker's gait converge in dt? A series of steps, and the gait cycles each step can
reach (issue #15).

    .venv/bin/python benchmarks/walker_convergence.py [--seconds 40] [--gains 2006]

Prints, for the published gains on Geyer's ground:

1. the gait (speed, step length, cadence) at dt = 1, 0.5, 0.25 and 0.125 ms from Geyer's start
   (a method of first order would halve the difference at each halving of dt);
2. at each dt, the gait reached from initial speeds of 1.1 ... 1.5 m/s: if the same dt
   reaches two distinct gaits from two starts, the model has (at least) two attracting gait
   cycles, and the difference across dt is the start falling into one basin or the other, not
   a discretisation error;
3. at each dt, the gait's metrics over the first and second half of the walk (settled or not).

Walks of ``--seconds`` each, metrics over the steady strides of the second half.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from myotendon.walker import walk  # noqa: E402
from myotendon.walker.gait import gait_metrics  # noqa: E402


def _half(res, which: str):
    """Metrics over one half of the walk (rows cut, then the gait's own metrics)."""
    import dataclasses

    n = len(res.t)
    sel = slice(0, n // 2) if which == "first" else slice(n // 2, n)
    cut = dataclasses.replace(
        res, t=res.t[sel], qpos=res.qpos[sel], qvel=res.qvel[sel], angles=res.angles[sel],
        lean=res.lean[sel], grf=res.grf[sel], contact=res.contact[sel], points=res.points[sel],
        signals=res.signals[sel], muscles={k: v[sel] for k, v in res.muscles.items()},
        muscle_energy=res.muscle_energy[sel] if len(res.muscle_energy) else res.muscle_energy,
        limits=res.limits[sel], energy=None)
    return gait_metrics(cut)


def _line(label, res, m):
    return (f"{label}: {'fell ' + format(res.t_end, '.2f') + ' s' if res.fell else 'walks':>10s}"
            f"  speed {m['speed']:.4f} m/s  step {m['step_length']:.4f} m  cadence "
            f"{m['cadence']:.2f}/min")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=40.0)
    ap.add_argument("--gains", default="2006")
    ap.add_argument("--dts", default="1,0.5,0.25,0.125", help="steps [ms]")
    ap.add_argument("--speeds", default="1.1,1.2,1.3,1.4,1.5", help="initial speeds [m/s]")
    args = ap.parse_args()
    dts = [float(x) * 1e-3 for x in args.dts.split(",")]
    speeds = [float(x) for x in args.speeds.split(",")]
    print(f"{args.gains} gains, Geyer's ground, {args.seconds:g} s walks; metrics over the "
          f"steady strides of the second half\n")
    print("1. from Geyer's start (1.3 m/s):")
    late = {}
    for dt in dts:
        res = walk(args.seconds, gains=args.gains, dt=dt, record_every=0.001, figures=False)
        late[dt] = _half(res, "second")
        early = _half(res, "first")
        print(_line(f"  dt = {dt * 1e3:6.3f} ms", res, late[dt])
              + f"   (first half: speed {early['speed']:.4f})")
    for a, b in zip(dts, dts[1:]):
        d_speed = 100 * (late[a]["speed"] - late[b]["speed"]) / late[b]["speed"]
        d_step = 100 * (late[a]["step_length"] - late[b]["step_length"]) / late[b]["step_length"]
        print(f"  {a * 1e3:g} ms vs {b * 1e3:g} ms: speed {d_speed:+.2f} %, step length "
              f"{d_step:+.2f} %")
    print("\n2. the gait reached from other initial speeds, at each dt:")
    table = {}
    for dt in dts[:3]:
        for v0 in speeds:
            res = walk(args.seconds, gains=args.gains, dt=dt, speed=v0, record_every=0.001,
                       figures=False)
            m = _half(res, "second")
            table[dt, v0] = m["speed"]
            print(_line(f"  dt = {dt * 1e3:6.3f} ms, v0 = {v0:.2f} m/s", res, m))
    print("\n   speeds reached [m/s] (rows: dt, columns: initial speed):")
    print("   " + " " * 10 + "".join(f"{v:>9.2f}" for v in speeds))
    for dt in dts[:3]:
        print(f"   {dt * 1e3:7.3f} ms" + "".join(f"{table[dt, v]:9.4f}" for v in speeds))
    for dt in dts[:3]:
        vals = np.array([table[dt, v] for v in speeds])
        vals = vals[np.isfinite(vals)]
        if len(vals):
            print(f"   at {dt * 1e3:g} ms the gaits span {vals.min():.4f}-{vals.max():.4f} m/s "
                  f"({100 * (vals.max() / vals.min() - 1):.1f} %)")


if __name__ == "__main__":
    main()
