"""The one Numba policy of the package.

Every compiled kernel is decorated with :data:`kernel` at module scope, so caching, the error
model and fast-math are decided here once. Of the fast-math flags only ``contract`` (fused
multiply-add) is on. ``arcp`` (a division may become a multiplication by a reciprocal) was on,
but whether LLVM uses a reciprocal depends on the code around an inlined kernel, and the same
muscle step rounded differently in the compiled MuJoCo loop than in the Python one; the kernels
now write the reciprocals they want (see :func:`myotendon.curves.df_se`). The flags that let LLVM
assume there is no NaN or inf (``nnan``, ``ninf``, and ``fast``, which implies them) stay off
too: they would remove the guards that keep NaN and inf out of the results.

Results are bitwise the same from run to run on one machine. Fusion can still differ with the
context a kernel is inlined into (a scalar call of ``df_v`` and the same call inside a loop may
differ in the last bit), so equality across contexts is tested where it matters rather than
assumed: the compiled and Python MuJoCo loops, a muscle alone and among others, the SIMD and the
scalar implicit solver.
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

import numba


def _drop_stale_caches(package: Path) -> None:
    """Delete the package's Numba cache files when any of its sources changed.

    Numba keys a cached kernel by its own file only, so a kernel that inlines or calls a kernel
    from another file would keep running the old code after that file changes. One hash over
    every source of the package, kept beside the caches, catches that. Unwritable installs are
    left alone (they cannot change either).
    """
    sources = sorted(package.rglob("*.py"))
    digest = hashlib.sha256()
    for src in sources:
        digest.update(src.relative_to(package).as_posix().encode())
        digest.update(src.read_bytes())
    stamp = package / "__pycache__" / "kernels.sha256"
    try:
        if stamp.exists() and stamp.read_text() == digest.hexdigest():
            return
        for cache in [*package.rglob("__pycache__/*.nbi"), *package.rglob("__pycache__/*.nbc")]:
            cache.unlink(missing_ok=True)
        stamp.parent.mkdir(exist_ok=True)
        stamp.write_text(digest.hexdigest())
    except OSError:
        pass


_drop_stale_caches(Path(__file__).resolve().parent)

FASTMATH = frozenset({"contract"})
"""The fast-math flags of every compiled function (see the module docstring)."""

kernel = functools.partial(
    numba.njit, cache=True, nogil=True, fastmath=set(FASTMATH), error_model="numpy"
)
"""Decorator for scalar and loop kernels (``numba.njit`` with the package's policy)."""

ufunc = functools.partial(numba.vectorize, cache=True, nopython=True, fastmath=set(FASTMATH))
"""Decorator for the broadcasting NumPy ufuncs built from scalar kernels, with the fast-math
flags of :data:`kernel`: an inlined kernel is compiled with its caller's flags, and without
fused multiply-add a ufunc would round unlike the kernel it wraps."""

STAGE_OPTIONS = {"cache": True, "nogil": True, "fastmath": set(FASTMATH), "error_model": "numpy"}
"""``jit_options`` of the type-dispatched stage implementations (see :func:`select`)."""


def select(registry: dict, kind, role: str):
    """The implementation registered for ``kind``'s NamedTuple class, for an ``@overload``.

    A *seam* of a compiled loop is a stub function overloaded once: its implementation is
    picked at compile time from the class of its first argument, so a loop compiles only the
    kinds it is called with, new kinds plug in by registering a function (no edit of the
    loop), and the loop stays cacheable (a NamedTuple class pickles by name; a dispatcher
    passed as an argument or caught in a closure does not). ``registry`` maps classes to
    plain Python functions with the stub's parameters.

    Caveat: Numba's cache of a loop follows the loop's own file and the package's sources (see
    :func:`_drop_stale_caches`); a kind registered from outside the package whose code changes
    needs ``NUMBA_CACHE_DIR`` cleared, or ``cache=False``-compiled loops.
    """
    from numba import types

    cls = getattr(kind, "instance_class", None) if isinstance(kind, types.BaseNamedTuple) else None
    if cls in registry:
        return registry[cls]
    known = ", ".join(sorted(c.__name__ for c in registry)) or "none"
    raise numba.core.errors.TypingError(f"no {role} implementation for {kind}; known: {known}")
