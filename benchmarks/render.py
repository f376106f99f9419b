"""Rendering a 2 s planar-arm run at 30 frames/s with MuJoCo (``myotendon.viz.render``) against
the 2-D Matplotlib animation (``myotendon.viz.animate``, as ``myotendon run --gif`` writes it),
from one run, alternating in one process (issue #13).

    .venv/bin/python benchmarks/render.py [--repeats 3] [--out benchmarks/out/render.json]

Each round times, on the same recorded run: the 2-D GIF (80 frames, the command's default);
the rendered MP4 and GIF at 30 frames/s, 640 x 480 (61 frames; wall time of the whole call:
planning, the child process that draws, encoding). Prints the median and minimum of each and
the ratios of the rendered videos to the 2-D animation (below 1: rendering is faster).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

import myotendon.mujoco as mm  # noqa: E402
from myotendon.viz.animate import animate  # noqa: E402
from myotendon.viz.arm_demo import DEMO_KEY, flex_extend_excitation  # noqa: E402
from myotendon.viz.render import render, video_encoder_missing  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", type=Path, default=Path(__file__).with_name("out") / "render.json")
    args = ap.parse_args()

    arm = mm.load_builtin("planar_arm")
    result = arm.simulate(2.0, flex_extend_excitation(arm.names), key=DEMO_KEY)
    result.raise_for_status()
    tmp = Path(tempfile.mkdtemp(prefix="myotendon-bench-render-"))
    cases = {"2-D animation (GIF, 80 frames)": lambda: animate(arm, result, tmp / "a.gif")}
    if not video_encoder_missing("x.mp4"):
        cases["rendered MP4 (30 fps, 61 frames)"] = lambda: render(result, tmp / "r.mp4", model=arm,
                                                                   fallback=False).frames
    cases["rendered GIF (30 fps, 61 frames)"] = lambda: render(result, tmp / "r.gif", model=arm,
                                                               fallback=False).frames
    render(result, tmp / "warm.gif", model=arm, fps=2, width=64, height=48, fallback=False)
    times: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(args.repeats):
        for name, call in cases.items():
            t0 = time.perf_counter()
            call()
            times[name].append(time.perf_counter() - t0)
    base = "2-D animation (GIF, 80 frames)"
    print(f"{'what':<36}{'median [s]':>12}{'min [s]':>10}{'ratio to 2-D (median)':>24}")
    rows = {}
    for name, ts in times.items():
        med, low = statistics.median(ts), min(ts)
        ratio = med / statistics.median(times[base])
        rows[name] = {"median_s": med, "min_s": low, "ratio_to_2d": ratio, "times_s": ts}
        print(f"{name:<36}{med:12.2f}{low:10.2f}{ratio:24.2f}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(rows, indent=2))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
