"""No file half-written (issue #9): ``myotendon run`` killed with SIGKILL at random moments while
it writes its CSV, .sto, PNG, GIF and JSON files leaves every file under its final name whole,
and the next run into the folder deletes the killed run's temporary files."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ARGS = ["run", "hanging_mass", "--duration", "0.02", "--gif", "--overwrite"]
SEED = 20100263


def _start(out: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "myotendon", *ARGS, "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _whole(path: Path, reference: Path) -> bool:
    """A file is whole if it is byte for byte the complete run's (the run is deterministic),
    or, for JSON (which holds wall times), if it parses."""
    if path.suffix == ".json":
        try:
            json.loads(path.read_text())
            return True
        except ValueError:
            return False
    return path.read_bytes() == (reference / path.name).read_bytes()


def _writing(out: Path, done: int) -> bool:
    """Whether a temporary file is open in ``out`` with at least ``done`` final files beside it."""
    try:
        entries = [e.name for e in os.scandir(out)]
    except FileNotFoundError:
        return False
    hidden = [n for n in entries if n.startswith(".") and ".tmp" in n]
    return bool(hidden) and len(entries) - len(hidden) >= done


def test_a_run_killed_while_writing_leaves_no_truncated_file(tmp_path):
    ref = tmp_path / "ref"
    t0 = time.perf_counter()
    assert _start(ref).wait(timeout=600) == 0
    total = time.perf_counter() - t0
    names = {p.name for p in ref.iterdir()}
    assert {"animation.gif", "summary.json", "muscles.csv", "joint_angles.png"} <= names
    out = tmp_path / "out"
    rng = np.random.default_rng(SEED)
    # the writing is the last part of the run (after imports and the simulation): kill there
    killed_mid_write = 0
    # two kills at random moments of the writing (the last part of the run, after the imports
    # and the simulation), two the moment a temporary file shows up with k files already done
    plans = [("at", d) for d in rng.uniform(0.4 * total, 1.0 * total, 2)]
    plans += [("temp", int(k)) for k in rng.integers(0, len(names) - 1, 2)]
    for kind, value in plans:
        proc = _start(out)
        if kind == "at":
            time.sleep(value)
        else:
            while proc.poll() is None and not _writing(out, value):
                time.sleep(0.005)
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        if not out.exists():
            continue
        for p in out.iterdir():
            if not p.name.startswith("."):
                assert p.name in names and _whole(p, ref), f"{p.name} is truncated ({kind} {value})"
        killed_mid_write += any(p.name.startswith(".") for p in out.iterdir())
    assert killed_mid_write >= 1      # the kills hit the writing (a temporary file was open)
    assert _start(out).wait(timeout=600) == 0
    assert {p.name for p in out.iterdir()} == names          # the temporary files are gone
    for p in out.iterdir():
        assert _whole(p, ref), p.name
