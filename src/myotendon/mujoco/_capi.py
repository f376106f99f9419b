"""MuJoCo's C step functions, callable from Numba-compiled code (DESIGN principle 5).

The compiled time loop (:mod:`myotendon.mujoco.loop`) calls ``mj_step1`` and ``mj_step2`` of the
very ``libmujoco`` that the ``mujoco`` Python package loaded, on the raw ``mjModel*`` and
``mjData*`` behind ``MjModel._address`` and ``MjData._address``; it reads and writes ``MjData``'s
arrays (``ten_length``, ``ctrl``, ``qpos``, ...) through the NumPy views the bindings expose,
which alias MuJoCo's own memory, so nothing is copied per step.

How the functions are bound, and why not ``ctypes``
---------------------------------------------------
A ``ctypes`` function pointer works inside ``@njit`` code, but Numba cannot cache such a function
("it uses dynamic globals"): the pointer's address differs per process. Here the functions are
declared by *name* (``numba.types.ExternalFunction``) after the library is loaded into LLVM's
symbol table (``llvmlite.binding.load_library_permanently``); the compiled code then refers to
the symbol, which is resolved when the code is loaded, so the loop is cached like every other
kernel of the package. Loading the library a second time returns the handle the ``mujoco``
package already holds (one copy of the library in the process; checked in the tests).

The pointers are passed as ``uintp`` integers: on the platforms MuJoCo supports, a pointer
argument and a pointer-sized integer are passed identically by the C calling convention.

MuJoCo's profiling timer
------------------------
MuJoCo times the stages of every step (``mjData.timer``) only when the global callback
``mjcb_time`` is set; the C library leaves it unset, and the ``mujoco`` Python package sets it
when imported (two clock reads per timed stage, a few dozen per step). Those reads cost time
on every step (``benchmarks/walker.py`` measures how much), and the coupled loop never reads
``mjData.timer``, so :func:`timer_off` unsets the callback while a
loop runs and puts it back afterwards. Timing is the callback's only effect: the simulation's
numbers are the same with and without it (the tests check it).

>>> import mujoco
>>> from myotendon.mujoco import _capi
>>> _capi.LIBRARY.name.startswith("libmujoco")
True
>>> _capi.mujoco is mujoco   # the real package, not myotendon.mujoco
True
"""

from __future__ import annotations

import contextlib
import ctypes
import threading
from collections.abc import Iterator
from pathlib import Path

import llvmlite.binding as llvm
import mujoco
from numba import types

__all__ = ["LIBRARY", "callbacks_set", "mj_comPos", "mj_comVel", "mj_factorM", "mj_fullM", "mj_integratePos",
           "mj_jacSite", "mj_kinematics", "mj_makeM", "mj_rne", "mj_solveM", "mj_solveM2", "mj_step",
           "mj_step1", "mj_step2", "mju_addToScl", "mju_sub", "timer_off"]


def _library() -> Path:
    # the shared library shipped inside the mujoco wheel, e.g. libmujoco.so.4.0.1
    root = Path(mujoco.__file__).parent
    found = sorted(root.glob(f"libmujoco.so.{mujoco.__version__}")) or sorted(
        root.glob("libmujoco.so*")) or sorted(root.glob("libmujoco*.dylib")) or sorted(
        root.glob("mujoco*.dll"))
    if not found:
        raise ImportError(f"no libmujoco shared library in {root} (mujoco {mujoco.__version__})")
    return found[0]


LIBRARY: Path = _library()
"""Path of the MuJoCo shared library whose functions the compiled loop calls."""

llvm.load_library_permanently(str(LIBRARY))

_SIG = types.void(types.uintp, types.uintp)
mj_step = types.ExternalFunction("mj_step", _SIG)
"""``void mj_step(const mjModel* m, mjData* d)``: one full step."""
mj_step1 = types.ExternalFunction("mj_step1", _SIG)
"""``void mj_step1(const mjModel* m, mjData* d)``: position and velocity stages (before ctrl)."""
mj_step2 = types.ExternalFunction("mj_step2", _SIG)
"""``void mj_step2(const mjModel* m, mjData* d)``: actuation, acceleration and integration."""

# the stages of mj_step1 that a model without actuators, tendons, sensors, passive forces and
# constraints needs (myotendon.mujoco.loop's lean pipeline)
mj_kinematics = types.ExternalFunction("mj_kinematics", _SIG)
"""``void mj_kinematics(const mjModel* m, mjData* d)``: body, geom and site poses."""
mj_comPos = types.ExternalFunction("mj_comPos", _SIG)
"""``void mj_comPos(const mjModel* m, mjData* d)``: centre-of-mass frames, motion axes."""
mj_makeM = types.ExternalFunction("mj_makeM", _SIG)
"""``void mj_makeM(const mjModel* m, mjData* d)``: the inertia matrix (composite rigid bodies)."""
mj_factorM = types.ExternalFunction("mj_factorM", _SIG)
"""``void mj_factorM(const mjModel* m, mjData* d)``: its tree-sparse ``L'DL`` factor."""
mj_comVel = types.ExternalFunction("mj_comVel", _SIG)
"""``void mj_comVel(const mjModel* m, mjData* d)``: centre-of-mass velocities."""
mj_rne = types.ExternalFunction("mj_rne",
                                types.void(types.uintp, types.uintp, types.int32, types.uintp))
"""``void mj_rne(const mjModel* m, mjData* d, int flg_acc, mjtNum* result)``: recursive
Newton-Euler; with ``flg_acc = 0`` the bias force (Coriolis, centrifugal, gravity) into
``result``."""
mj_integratePos = types.ExternalFunction(
    "mj_integratePos", types.void(types.uintp, types.uintp, types.uintp, types.float64))
"""``void mj_integratePos(const mjModel* m, mjtNum* qpos, const mjtNum* qvel, mjtNum dt)``:
``qpos`` advanced by ``qvel`` over ``dt`` (quaternions on their manifold)."""

mju_sub = types.ExternalFunction(
    "mju_sub", types.void(types.uintp, types.uintp, types.uintp, types.int32))
"""``void mju_sub(mjtNum* res, const mjtNum* vec1, const mjtNum* vec2, int n)``: ``res = vec1 -
vec2``, MuJoCo's own (its rounding is the one ``mj_step2`` gets)."""
mju_addToScl = types.ExternalFunction(
    "mju_addToScl", types.void(types.uintp, types.uintp, types.float64, types.int32))
"""``void mju_addToScl(mjtNum* res, const mjtNum* vec, mjtNum scl, int n)``: ``res += vec scl``,
MuJoCo's own (the package's kernels may fuse a multiply and an add; MuJoCo's Euler step does
not)."""

mj_fullM = types.ExternalFunction("mj_fullM", types.void(types.uintp, types.uintp, types.uintp))
"""``void mj_fullM(const mjModel* m, const mjData* d, mjtNum* dst)``: the dense inertia matrix
(``nv x nv``, row-major) into ``dst`` (pass ``array.ctypes.data``)."""
mj_jacSite = types.ExternalFunction(
    "mj_jacSite", types.void(types.uintp, types.uintp, types.uintp, types.uintp, types.int32))
"""``void mj_jacSite(const mjModel* m, const mjData* d, mjtNum* jacp, mjtNum* jacr, int site)``:
the ``3 x nv`` translation Jacobian of a site into ``jacp`` (``jacr`` may be 0)."""
mj_solveM = types.ExternalFunction(
    "mj_solveM", types.void(types.uintp, types.uintp, types.uintp, types.uintp, types.int32))
"""``void mj_solveM(const mjModel* m, mjData* d, mjtNum* x, const mjtNum* y, int n)``: ``x = M^-1
y`` for ``n`` right-hand sides (rows of ``nv``), by the tree-sparse ``L'DL`` factor of the inertia
that ``mj_step1`` computed (``x`` may be ``y``)."""
mj_solveM2 = types.ExternalFunction(
    "mj_solveM2",
    types.void(types.uintp, types.uintp, types.uintp, types.uintp, types.uintp, types.int32))
"""``void mj_solveM2(const mjModel* m, mjData* d, mjtNum* x, const mjtNum* y, const mjtNum*
sqrtInvD, int n)``: half of ``mj_solveM``, ``x = sqrtInvD L'^-1 y`` for ``n`` right-hand sides
(rows of ``nv``), with ``sqrtInvD`` the square roots of ``mjData.qLDiagInv`` (``1/diag(D)``) as
the caller passes them; then ``y' M^-1 y = x' x``."""


_LIB = ctypes.CDLL(str(LIBRARY))  # the same handle the mujoco package holds
_MJCB_TIME = ctypes.c_void_p.in_dll(_LIB, "mjcb_time")


def callbacks_set(names: tuple[str, ...] = ("mjcb_control", "mjcb_passive")) -> list[str]:
    """Which of MuJoCo's global callbacks ``names`` are set now (``mujoco.set_mjcb_control``
    ...): ``mj_step1`` calls ``mjcb_control`` and the passive stage ``mjcb_passive``.

    >>> callbacks_set()
    []
    """
    return [n for n in names if ctypes.c_void_p.in_dll(_LIB, n).value is not None]
_timer_lock = threading.Lock()
_timer_users = 0
_timer_saved: int | None = None


@contextlib.contextmanager
def timer_off() -> Iterator[None]:
    """MuJoCo's profiling timer callback ``mjcb_time`` unset while the block runs, then put
    back (module docstring). Nested and concurrent uses are counted: the callback returns when
    the last one ends. MuJoCo's ``mjData.timer`` does not advance meanwhile, in any thread.

    >>> with timer_off():
    ...     _MJCB_TIME.value is None
    True
    """
    global _timer_users, _timer_saved
    with _timer_lock:
        if _timer_users == 0:
            _timer_saved = _MJCB_TIME.value
            _MJCB_TIME.value = None
        _timer_users += 1
    try:
        yield
    finally:
        with _timer_lock:
            _timer_users -= 1
            if _timer_users == 0:
                _MJCB_TIME.value = _timer_saved
