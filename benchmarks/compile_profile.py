"""Where a cold first call's compilation goes: every function Numba compiles, how often, how long.

Runs one probe in this process (run it in a fresh one, with an empty ``NUMBA_CACHE_DIR``, or it
measures cache loads) and listens to Numba's compile events (``numba.core.event``): each
``numba:compile`` event is one function compiled for one signature; its *self* time excludes the
functions compiled while it was (a callee's own compile, an overload's standalone compile).
Times are CPU time of the process (``time.process_time``). The compiler passes' self times are
summed by pass name as well (``NativeLowering`` includes LLVM's optimisation of the function).

    NUMBA_CACHE_DIR=$(mktemp -d) python benchmarks/compile_profile.py arm [--top 30]
    NUMBA_CACHE_DIR=$(mktemp -d) python benchmarks/compile_profile.py implicit

Probes: ``arm`` a 10 ms coupled run of ``load_builtin("planar_arm")``, ``mass`` the same of
the hanging mass, ``implicit`` ``myotendon.simulate`` of one muscle, ``method="implicit"``.
"""

from __future__ import annotations

import argparse
import collections
import json
import sys
import time

from numba.core import event


class _Stack(event.Listener):
    """Self and total CPU time of nested events, keyed by a label of each event."""

    def __init__(self, label):
        self.label = label
        self.stack: list[list] = []  # [label, start, child time]
        self.records: list[tuple[str, float, float]] = []  # label, total, self

    def on_start(self, ev):
        self.stack.append([self.label(ev), time.process_time(), 0.0])

    def on_end(self, ev):
        label, start, child = self.stack.pop()
        total = time.process_time() - start
        self.records.append((label, total, total - child))
        if self.stack:
            self.stack[-1][2] += total


def _compile_label(ev) -> str:
    disp = ev.data["dispatcher"]
    fn = disp.py_func
    args = ", ".join(type(a).__name__ if len(str(a)) > 40 else str(a) for a in ev.data["args"])
    return f"{fn.__module__}.{fn.__qualname__}({args})"


def _pass_label(ev) -> str:
    return f'{ev.data["name"].split(" [")[0]} [{ev.data["module"]}.{ev.data["qualname"]}]'


def probe(what: str):
    if what == "implicit":
        import myotendon
        from myotendon.presets import geyer_herr_2010
        ms = geyer_herr_2010().select(["VAS"])
        length = ms["VAS"].l_opt + ms["VAS"].l_slack
        return lambda: myotendon.simulate(ms, 0.01, 1e-3, length, 0.5, method="implicit")
    import myotendon.mujoco as mm
    model = mm.load_builtin({"arm": "planar_arm", "mass": "hanging_mass"}[what])
    return lambda: model.simulate(0.01, 0.3)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("probe", choices=["arm", "mass", "implicit"])
    parser.add_argument("--top", type=int, default=25, help="rows of the compile table")
    parser.add_argument("--json", help="write the records to this file")
    args = parser.parse_args(argv)
    run = probe(args.probe)
    compiles, passes = _Stack(_compile_label), _Stack(_pass_label)
    t0 = time.process_time()
    with event.install_listener("numba:compile", compiles), \
            event.install_listener("numba:run_pass", passes):
        run()
    first = time.process_time() - t0
    t0 = time.process_time()
    run()
    again = time.process_time() - t0
    by_fn: dict[str, list] = collections.defaultdict(lambda: [0, 0.0, 0.0])
    for label, total, own in compiles.records:
        row = by_fn[label]
        row[0] += 1
        row[1] += total
        row[2] += own
    by_pass: dict[str, float] = collections.defaultdict(float)
    by_pass_fn: dict[str, list] = collections.defaultdict(lambda: [0, 0.0])
    for label, _, own in passes.records:
        by_pass[label.split(" [")[0]] += own
        by_pass_fn[label][0] += 1
        by_pass_fn[label][1] += own
    print(f"probe {args.probe}: first call {first:.2f} s CPU, again {again:.3f} s; "
          f"{len(compiles.records)} compiles, their self times sum to "
          f"{sum(r[2] for r in compiles.records):.2f} s")
    print(f"{'n':>3s} {'total s':>8s} {'self s':>7s}  function(signature)")
    for label, (n, total, own) in sorted(by_fn.items(), key=lambda kv: -kv[1][2])[:args.top]:
        print(f"{n:3d} {total:8.2f} {own:7.2f}  {label[:150]}")
    print("compiler passes, self time summed:")
    for label, own in sorted(by_pass.items(), key=lambda kv: -kv[1])[:8]:
        print(f"    {own:7.2f}  {label}")
    print("compiler passes by function (n runs, self time summed):")
    for label, (n, own) in sorted(by_pass_fn.items(), key=lambda kv: -kv[1][1])[:args.top]:
        print(f"{n:5d} {own:7.2f}  {label}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"first": first, "again": again, "compiles": compiles.records,
                       "passes": passes.records}, f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
