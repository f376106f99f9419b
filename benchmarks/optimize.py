"""The optimiser's own cost: evaluations per second of a CMA-ES run against the same
evaluations in a plain loop, measured side by side in one run (issue #10).

The scenario is a shipped one: ``hold_arm`` by default (planar arm, 2 sub-scenarios of 1.5 s
each per candidate), or ``walker_tuned`` (the GH2010 walker, 8 walks per candidate), where the
baseline is bare walker simulations of the same length. First the run in this process (``workers=0``) logs its candidates; the same
candidates are then evaluated again in a plain ``for`` loop (the baseline: no CMA-ES, no
logging, no checkpoint, no processes). Then the same search on a local pool of 1 and 2 worker
processes and, where Ray is installed, on a private Ray runtime with 2 CPUs. Printed per
executor: evaluations per second, the ratio to the loop's rate times the number of workers
(the ideal), and the overhead that remains. Time counts the generations only (worker start-up,
once per run, is reported apart).

    .venv/bin/python benchmarks/optimize.py [GENERATIONS] [--scenario hold_arm|walker_tuned]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from myotendon.optimize import load_scenario, optimize, read_history
from myotendon.optimize.cli import scenario_path


def _run(sc, out: Path, **kw) -> tuple[float, float]:
    """Wall time of the generations and the time to start the executor [s]."""
    t0 = time.perf_counter()
    res = optimize(sc, out, progress=False, report=False, **kw)
    total = time.perf_counter() - t0
    gens = float(np.sum(read_history(out).generations["seconds"]))
    assert res.generations == sc.optimizer.generations
    return gens, total - gens


def _seconds(folder: Path) -> float:
    """The evaluations' own wall time, summed (measured in the workers)."""
    from myotendon.files import read_table_csv

    cols, _ = read_table_csv(folder / "evaluations.csv")
    return float(np.sum(cols["seconds"]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("generations", nargs="?", type=int, default=8)
    ap.add_argument("--scenario", default="hold_arm", help="a shipped scenario's name")
    args = ap.parse_args()
    generations = args.generations
    sc = load_scenario(scenario_path(args.scenario)).with_optimizer(generations=generations)
    work = Path(tempfile.mkdtemp(prefix="bench-optimize-"))
    objective = sc.objective()
    objective.prepare()

    in_proc, _ = _run(sc, work / "in-process", workers=0)
    ref = read_history(work / "in-process")
    candidates = [sc.parameters.as_dict(x) for x in ref.x]
    t0 = time.perf_counter()
    for c in candidates:
        objective(c)
    loop = time.perf_counter() - t0
    n = len(candidates)
    loop_rate = n / loop
    print(f"{args.scenario}: {generations} generations of {sc.optimizer.popsize or 'default'} "
          f"candidates, {n} evaluations; {loop / n * 1e3:.1f} ms per evaluation in a plain loop")
    print(f"{'executor':<22}{'workers':>8}{'eval/s':>10}{'ideal':>10}{'of ideal':>10}"
          f"{'overhead':>10}{'own ms/gen':>12}{'own share':>11}{'start [s]':>11}")

    def row(name: str, workers: int, seconds: float, start: float | None,
            folder: Path | None = None) -> None:
        rate = n / seconds
        ideal = loop_rate * workers
        own = share = ""
        if folder is not None:
            busy = float(np.sum(read_history(folder).generations["seconds"]))
            in_evals = _seconds(folder) / workers
            own_s = (busy - in_evals) / generations
            own, share = f"{own_s * 1e3:>12.1f}", f"{(busy - in_evals) / busy:>11.1%}"
        print(f"{name:<22}{workers:>8}{rate:>10.1f}{ideal:>10.1f}{rate / ideal:>10.1%}"
              f"{1 - rate / ideal:>10.1%}{own or '':>12}{share or '':>11}"
              + (f"{start:>11.1f}" if start is not None else ""))

    row("plain loop", 1, loop, None)
    row("in process", 1, in_proc, None, work / "in-process")
    runs = [("local pool", 1, {"workers": 1}), ("local pool", 2, {"workers": 2})]
    try:
        import ray  # noqa: F401

        runs.append(("ray (local, 2 CPUs)", 2, {"ray": "local", "workers": 2}))
    except ImportError:
        print("ray: not installed (pip install 'myotendon[ray]')")
    for name, workers, kw in runs:
        out = work / f"{name}-{workers}".replace(" ", "_")
        if "ray" in kw:
            import ray

            ray.init(address="local", include_dashboard=False, num_cpus=2,
                     _node_ip_address="127.0.0.1", log_to_driver=False,
                     configure_logging=False)
        try:
            seconds, start = _run(sc, out, **kw)
        finally:
            if "ray" in kw:
                ray.shutdown()
        same = np.array_equal(read_history(out).x, ref.x)
        row(name, workers, seconds, start, out)
        if not same:
            print(f"  WARNING: {name} searched other candidates than the in-process run")
    print("overhead = 1 - eval/s / (workers x plain loop's eval/s): pickling, scheduling, "
          "logging, checkpointing and, above 1 worker, the cores' sharing with each other and "
          "with other processes;")
    print("own = a generation's wall time minus its evaluations' time / workers: the time the "
          "driver and the executor add (ask, tell, pickling, waiting, logs, checkpoint)")


if __name__ == "__main__":
    main()
