"""Never lose a run (issue #10): a run killed with SIGKILL in mid-generation resumes, loses at
most that generation, and then follows exactly the search of a run that was never stopped.

The run is the command line's, in a subprocess, on a pool of 2 workers; the resume runs on 1
worker and the reference in this process: the search must not depend on that either.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from myotendon.optimize import checkpoint, optimize, read_history

GENERATIONS = 7

SCENARIO = f"""
problem = "hold"
description = "The hanging mass held 3 cm up by length feedback, from two starts."

[settings]
model = "hanging_mass"
duration = 2.0
target = {{ lift = 0.03 }}
delay = 0.01

[parameters]
gain = {{ start = 1.0, low = 0.0, high = 10.0, scale = 1.0 }}
l_ref = {{ start = 1.0, low = 0.8, high = 1.2, scale = 0.05 }}
u0 = {{ start = 0.1, low = 0.0, high = 0.5, scale = 0.05 }}

[objective]
aggregate = "worst"
terms = {{ pose_error = 1.0, effort = 0.5 }}

[[subscenario]]
name = "at_rest"

[[subscenario]]
name = "low"
start = {{ lift = -0.05 }}

[optimizer]
seed = 4
popsize = 8
generations = {GENERATIONS}
"""

CLI = [sys.executable, "-c", "from myotendon.cli import main; main()", "optimize"]


def _data_lines(path: Path) -> int:
    if not path.is_file():
        return 0
    return max(0, len(path.read_text().splitlines()) - 1)


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        text = (task / "children").read_text() if (task / "children").exists() else ""
        out += [int(x) for x in text.split()]
    return out


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return False
    return stat.split(")")[-1].split()[0] != "Z"


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs Linux's /proc")
def test_kill_9_mid_generation_then_resume_follows_the_uninterrupted_search(tmp_path):
    scenario = tmp_path / "mass.toml"
    scenario.write_text(SCENARIO)
    optimize(scenario, tmp_path / "reference", workers=0, progress=False, report=False)
    ref = read_history(tmp_path / "reference")
    assert ref.x.shape == (GENERATIONS * 8, 3)

    out = tmp_path / "killed"
    proc = subprocess.Popen(CLI + [str(scenario), "--out", str(out), "--workers", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 300
        while _data_lines(out / "generations.csv") < 3:
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "the run did not reach generation 3"
            time.sleep(0.01)
        workers = _children(proc.pid)
        seconds = float((out / "generations.csv").read_text().splitlines()[-1].split(",")[7])
        time.sleep(0.5 * seconds)  # into the next generation's evaluations
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert len(workers) >= 2  # the pool's workers (and multiprocessing's resource tracker)
    deadline = time.monotonic() + 30
    while any(_alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(_alive(w) for w in workers), "workers outlived their killed driver"

    state = checkpoint.load(out)
    done = state.generation
    assert 3 <= done < GENERATIONS
    assert _data_lines(out / "generations.csv") in (done, done + 1)

    resumed = subprocess.run(CLI + [str(scenario), "--out", str(out), "--resume",
                                    "--workers", "1"], capture_output=True, text=True,
                             timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    first_line = [ln for ln in resumed.stderr.splitlines() if ln.startswith("gen ")][0]
    assert first_line.startswith(f"gen {done + 1}/{GENERATIONS}")
    got = read_history(out)
    assert np.array_equal(got.generations["generation"], np.arange(1, GENERATIONS + 1))
    assert np.array_equal(got.generation, ref.generation)
    assert np.array_equal(got.x, ref.x)  # bitwise: the CSVs hold exact decimal forms
    assert np.array_equal(got.f, ref.f)
    assert np.array_equal(got.generations["sigma"], ref.generations["sigma"])
    assert (out / "best.toml").read_text().split("[parameters]")[1] == (
        tmp_path / "reference" / "best.toml").read_text().split("[parameters]")[1]
    assert (out / "convergence.png").is_file() and (out / "index.html").is_file()
    assert not list(out.glob(".state.*"))


def test_resume_of_a_finished_run_extends_it_exactly(tmp_path):
    scenario = tmp_path / "mass.toml"
    scenario.write_text(SCENARIO.replace(f"generations = {GENERATIONS}", "generations = 2"))
    optimize(scenario, tmp_path / "a", workers=0, progress=False, report=False)
    more = optimize(scenario, tmp_path / "a", workers=0, resume=True, generations=4,
                    progress=False, report=False)
    assert more.resumed_from == 2 and more.generations == 4
    whole = optimize(scenario, tmp_path / "b", workers=0, generations=4, progress=False,
                     report=False)
    assert whole.best == more.best
    assert np.array_equal(read_history(tmp_path / "a").x, read_history(tmp_path / "b").x)
    os.remove(tmp_path / "a" / "evaluations.csv")
    with pytest.raises(Exception, match="shorter than the checkpoint"):
        optimize(scenario, tmp_path / "a", workers=0, resume=True, generations=5,
                 progress=False, report=False)
