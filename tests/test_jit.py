"""The seam mechanism of myotendon._jit: dispatch by kind, inline and called seams, and what
Numba compiles for each (counted with Numba's compile events)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import NamedTuple

import numba
import numpy as np
import pytest
from numba.core import event
from numba.core.errors import TypingError

from myotendon import _jit
from myotendon._jit import seam


class Double(NamedTuple):
    scale: float


class Shift(NamedTuple):
    by: np.ndarray


class Unknown(NamedTuple):
    pass


class Triple(NamedTuple):  # used by one test only: its signature is compiled there first
    scale: float


class Half(NamedTuple):  # likewise
    pass


def _double(kind, x, out):
    for i in range(x.shape[0]):
        out[i] = kind.scale * x[i]
    return out.shape[0]


def _shift(kind, x, out):
    for i in range(x.shape[0]):
        out[i] = x[i] + kind.by[i]
    return -1


def _triple(kind, x, out):
    for i in range(x.shape[0]):
        out[i] = kind.scale * x[i]
    return out.shape[0]


def _halve(kind, x, out):
    for i in range(x.shape[0]):
        out[i] = 0.5 * x[i]
    return 0


INLINED = {Double: _double, Shift: _shift, Triple: _triple}
CALLED = {Double: _halve, Half: _halve}


@seam(INLINED, "transform")
def transform(kind, x, out):
    """Writes ``out`` from ``x`` by ``kind``."""


@seam(CALLED, "halving", policy="call")
def halve(kind, x, out):
    """Writes half of ``x`` into ``out``."""
    raise TypeError("halve is compiled code only; a hint")


@numba.njit
def _run_transform(kind, x, out, n):
    total = 0
    for _ in range(n):
        total += transform(kind, x, out)
    return total


@numba.njit
def _run_halve(kind, x, out):
    return halve(kind, x, out)


@numba.njit
def _run_halve_again(kind, x, out):
    return halve(kind, x, out) + halve(kind, x, out)


class _Events(event.Listener):
    def __init__(self):
        self.compiled: list[str] = []
        self.passes: list[str] = []

    def on_start(self, ev):
        if ev.kind == "numba:compile":
            self.compiled.append(ev.data["dispatcher"].py_func.__name__)
        else:
            self.passes.append(ev.data["name"])

    def on_end(self, ev):
        pass


def _listen():
    listener = _Events()
    return listener, (event.install_listener("numba:compile", listener),
                      event.install_listener("numba:run_pass", listener))


def test_stub_raises_from_python():
    with pytest.raises(TypeError, match="transform runs inside compiled code"):
        transform(Double(2.0), np.ones(2), np.zeros(2))
    with pytest.raises(TypeError, match="a hint"):
        halve(Double(2.0), np.ones(2), np.zeros(2))
    assert transform.__doc__.startswith("Writes") and transform.seam_policy == "inline"
    assert halve.seam_registry is CALLED


def test_unknown_policy_is_refused():
    with pytest.raises(ValueError, match="policy"):
        seam({}, "nothing", policy="sometimes")


def test_kinds_dispatch_by_class_in_compiled_code():
    x = np.array([1.0, 2.0, 3.0])
    out = np.zeros(3)
    assert _run_transform(Double(2.0), x, out, 2) == 6
    assert out.tolist() == [2.0, 4.0, 6.0]
    assert _run_transform(Shift(np.array([1.0, 1.0, 1.0])), x, out, 1) == -1
    assert out.tolist() == [2.0, 3.0, 4.0]
    assert _run_halve(Double(0.0), x, out) == 0 and out.tolist() == [0.5, 1.0, 1.5]


def test_unregistered_kind_names_the_known_ones():
    with pytest.raises(TypingError, match="no transform implementation for .*known: Double, Shift, Triple"):
        _run_transform(Unknown(), np.ones(1), np.zeros(1), 1)


@pytest.mark.skipif(not _jit.TYPED_ONCE, reason=f"Numba {numba.__version__}: inline seams use "
                    "plain @overload (myotendon._jit.TYPED_ONCE is False)")
def test_inline_seam_is_typed_once_and_not_compiled_on_its_own():
    @numba.njit
    def two_calls(kind, x, out):
        # two call sites with the same signature, and a loop the type inference revisits
        n = transform(kind, x, out)
        for _ in range(3):
            n += transform(kind, x, out)
        return n

    listener, (a, b) = _listen()
    with a, b:
        kind = Triple(3.0)
        assert two_calls(kind, np.ones(2), np.zeros(2)) == 8
    assert "two_calls" in listener.compiled
    assert "_triple" not in listener.compiled  # inlined only, never a function of its own
    untyped_runs = [p for p in listener.passes if p.startswith("translate_bytecode [_triple]")]
    assert len(untyped_runs) == 1, listener.passes


def test_called_seam_is_compiled_once_for_every_caller(tmp_path):
    # in a fresh process with an empty cache: a called seam's implementation is cached on disk
    script = """
import json, sys
import numpy as np
sys.path.insert(0, sys.argv[1])
import test_jit as t
listener, (a, b) = t._listen()
x, out = np.array([4.0]), np.zeros(1)
with a, b:
    r1 = int(t._run_halve_again(t.Half(), x, out))
    r2 = int(t._run_halve(t.Half(), x, out))
print(json.dumps({"results": [r1, r2, float(out[0])], "compiled": listener.compiled}))
"""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    p = subprocess.run([sys.executable, "-c", script, str(Path(__file__).parent)], env=env,
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    got = json.loads(p.stdout.strip().splitlines()[-1])
    assert got["results"] == [0, 0, 2.0]
    assert got["compiled"].count("_run_halve") == 1 and got["compiled"].count("_run_halve_again") == 1
    assert got["compiled"].count("_halve") == 1  # one function, called by both loops
