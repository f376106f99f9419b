"""60 s of the planar arm under random excitations, many of them exactly zero, with the
error-controlled coupled method: the run must end without a failed step.

Excitations: for each of the seven muscles, a value held 0.1 s, uniform on [0, 1] with 40 % of
them exactly 0 (and every muscle at 0 for the first 0.1 s, so the muscles start at a = 0).

    python benchmarks/arm_zero.py [--rtol 1e-6] [--seed 0] [--method ars443|ark436|ark548]

prints the counters (accepted, rejected, failed steps, forward-dynamics evaluations), the
smallest activation reached and the wall and CPU time.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

import myotendon.mujoco as mm


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rtol", type=float, default=1e-6)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--method", choices=("ars443", "ark436", "ark548"), default="ars443")
    args = parser.parse_args(argv)
    arm = mm.load_builtin("planar_arm")
    rng = np.random.default_rng(args.seed)
    n_hold = int(round(args.duration / 0.1))
    rows = rng.uniform(0.0, 1.0, (n_hold, arm.n_muscles))
    rows[rng.uniform(size=rows.shape) < 0.4] = 0.0
    rows[0] = 0.0
    table = np.repeat(rows, 100, axis=0)  # held 0.1 s on the 1 ms excitation grid
    t0, c0 = time.perf_counter(), time.process_time()
    res = arm.simulate(args.duration, table, method=args.method, rtol=args.rtol,
                       atol=args.rtol / 100, t_eval=np.arange(0, n_hold * 10 + 1) * 0.01)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    zeros = int(np.sum(rows == 0.0))
    print(f"planar arm, {args.duration:g} s, {n_hold} held excitations per muscle ({zeros} of "
          f"{rows.size} exactly 0), {args.method}, rtol {args.rtol:g}: {res.message}")
    print(f"counters {res.counters}; smallest activation {res.muscles.a.min():.3g}; "
          f"all states finite: {bool(np.all(np.isfinite(res.qpos)))}; wall {wall:.1f} s, "
          f"CPU {cpu:.1f} s")
    return 0 if res.success and res.counters["failed"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
