"""Before and after, in one run: this tree against an earlier commit of the project.

Each probe runs in a fresh Python process, alternating between the two trees (``--rounds``
times), so both see the same machine load; the minimum over the rounds is reported with the
ratio after/before. Times are CPU times of the probing thread (``time.thread_time``; the cold
probes ``time.process_time``), not wall time: on a shared machine a process's wall time grows
with the load of others, its CPU time far less, and everything probed runs on one thread.
The earlier commit is checked out with ``git worktree`` into a temporary
folder, and each tree gets its own empty Numba cache, so the cold-compile probes really compile.

Probes (each prints one JSON line; the same code runs on both trees, through the public API
both have):

* ``coupled_us_per_step``: marginal CPU time per 1 ms step of ``load_builtin(name).simulate``
  (a 10.5 s run minus a 0.5 s run, best of 3, nothing recorded but the end) for the hanging
  mass (one muscle) and the planar arm (six muscles, two joints);
* ``implicit_ns_per_muscle_step``: ``myotendon.simulate`` of 10 000 VAS muscles at 1 ms with the
  implicit method (200 steps, best of 3), per muscle-step;
* ``cold_s``: the first call in a fresh process with an empty cache, minus the same call once
  compiled: ``simulate(method="implicit")`` of one muscle, and a 10 ms coupled arm run.

    python benchmarks/before_after.py [--before 83ed208] [--rounds 3] [--skip-cold]

``--before`` defaults to the last commit before the coupled loop was rebuilt as named stages
(issue #8). Writes benchmarks/out/before_after.json.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
BEFORE = "83ed208"

WARM = r"""
import json, time
import numpy as np
import myotendon, myotendon.mujoco as mm
from myotendon.params import MuscleSet
from myotendon.presets import geyer_herr_2010

def best(f, n=3):
    ts = []
    for _ in range(n):
        t = time.thread_time(); f(); ts.append(time.thread_time() - t)
    return min(ts)

out = {}
for name in ("hanging_mass", "planar_arm"):
    m = mm.load_builtin(name)
    m.simulate(0.01, 0.3)
    short = best(lambda: m.simulate(0.5, 0.3, every=100000, moment_arms=False))
    long = best(lambda: m.simulate(10.5, 0.3, every=100000, moment_arms=False))
    out[f"coupled_us_per_step/{name}"] = (long - short) / 10000 * 1e6
vas = geyer_herr_2010()["VAS"]
n = 10000
many = MuscleSet([vas.replace(name=f"m{i}") for i in range(n)])
l_mtu = vas.l_opt + vas.l_slack
myotendon.simulate(many, 0.002, 1e-3, l_mtu, 0.5, record=["a"], every=1000)
t = best(lambda: myotendon.simulate(many, 0.2, 1e-3, l_mtu, 0.5, record=["a"], every=1000))
out["implicit_ns_per_muscle_step/10000"] = t / (200 * n) * 1e9
print(json.dumps(out))
"""

COLD = r"""
import json, sys, time
what = sys.argv[1]
import myotendon
from myotendon.presets import geyer_herr_2010
if what == "implicit":
    ms = geyer_herr_2010().select(["VAS"])
    l = ms["VAS"].l_opt + ms["VAS"].l_slack
    run = lambda: myotendon.simulate(ms, 0.01, 1e-3, l, 0.5, method="implicit")
else:
    import myotendon.mujoco as mm
    arm = mm.load_builtin("planar_arm")
    run = lambda: arm.simulate(0.01, 0.3)
t = time.process_time(); run(); first = time.process_time() - t
t = time.process_time(); run(); again = time.process_time() - t
print(json.dumps({f"cold_s/{what}": first - again}))
"""


def worktree(rev: str, into: Path) -> Path:
    """Check ``rev`` out into ``into`` (detached, no branch) and return its ``src`` folder."""
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-f", str(into), rev],
                   check=True, capture_output=True, text=True)
    return into / "src"


def probe(code: str, src: Path, cache: Path, *args: str) -> dict:
    env = dict(os.environ, PYTHONPATH=str(src), NUMBA_CACHE_DIR=str(cache))
    p = subprocess.run([sys.executable, "-c", code, *args], env=env, capture_output=True,
                       text=True, cwd=tempfile.gettempdir())
    if p.returncode != 0 or not p.stdout.strip():
        raise RuntimeError(f"probe failed on {src}:\n{p.stderr[-3000:]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def run(before: str, rounds: int, cold: bool) -> dict:
    with tempfile.TemporaryDirectory(prefix="myotendon-before-") as tmp:
        tmp = Path(tmp)
        trees = {"before": worktree(before, tmp / "tree"), "after": ROOT / "src"}
        samples: dict[str, dict[str, list[float]]] = {"before": {}, "after": {}}
        try:
            for r in range(rounds):
                for name, src in trees.items():
                    jobs = [(WARM, ())]
                    if cold:
                        jobs += [(COLD, ("implicit",)), (COLD, ("arm",))]
                    for code, args in jobs:
                        cache = tmp / f"cache-{name}-{r}-{'-'.join(args) or 'warm'}"
                        if code is WARM:
                            cache = tmp / f"cache-{name}-warm"
                        for key, value in probe(code, src, cache, *args).items():
                            samples[name].setdefault(key, []).append(value)
                    print(f"round {r + 1}/{rounds} {name} done", file=sys.stderr, flush=True)
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                            str(tmp / "tree")], capture_output=True)
    return samples


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", default=BEFORE, help="the earlier commit (default %(default)s)")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--skip-cold", action="store_true", help="skip the cold-compile probes")
    parser.add_argument("--out", type=Path, default=HERE / "out" / "before_after.json")
    args = parser.parse_args(argv)
    samples = run(args.before, args.rounds, not args.skip_cold)
    rows = []
    print(f"before = {args.before}, after = working tree; min over {args.rounds} alternating rounds;"
          f" load {os.getloadavg()[0]:.2f}, {platform.processor() or platform.machine()}")
    print(f"{'probe':44s} {'before':>10s} {'after':>10s} {'after/before':>13s}")
    for key in samples["before"]:
        b, a = min(samples["before"][key]), min(samples["after"][key])
        rows.append({"probe": key, "before": b, "after": a, "ratio": a / b,
                     "before_all": samples["before"][key], "after_all": samples["after"][key]})
        print(f"{key:44s} {b:10.3f} {a:10.3f} {a / b:13.3f}")
    args.out.parent.mkdir(exist_ok=True)
    tmp = args.out.with_suffix(".json.tmp")
    tmp.write_text(json.dumps({"before": args.before, "rounds": args.rounds, "rows": rows}, indent=1))
    tmp.replace(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
