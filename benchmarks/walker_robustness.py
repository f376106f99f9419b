"""What each gain set does in the robustness checks of docs/walker.md §13, as a Markdown table.

Runs :func:`myotendon.walker.robustness.checks` (the 300 s walk, the 60 s variants, 20 noise
draws of 30 s, pushes of +-200 N, the dt/2 comparison) for each gain set named, and prints one
row per check with what each set did. Real walks: a few minutes per set on a loaded machine.

    .venv/bin/python benchmarks/walker_robustness.py 2006 paper tuned
"""

from __future__ import annotations

import argparse
import time

from myotendon.walker.robustness import checks


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("gains", nargs="+", help="gain sets (2006, paper, tuned) or gain files")
    args = ap.parse_args()
    table: dict[str, dict[str, str]] = {}
    for g in args.gains:
        t0 = time.perf_counter()
        for c in checks(g):
            mark = "pass" if c.passed else "**fail**"
            table.setdefault(c.name, {})[g] = f"{mark}: {c.detail}"
        print(f"# {g}: {time.perf_counter() - t0:.0f} s of wall time", flush=True)
    print("| check | " + " | ".join(args.gains) + " |")
    print("|---|" + "---|" * len(args.gains))
    for name, row in table.items():
        print(f"| {name} | " + " | ".join(row.get(g, "") for g in args.gains) + " |")


if __name__ == "__main__":
    main()
