"""The one Numba policy of the package.

Every compiled kernel is decorated with :data:`kernel` at module scope, so caching, the error
model and fast-math are decided here once. Of the fast-math flags only ``contract`` (fused
multiply-add) is on. ``arcp`` (a division may become a multiplication by a reciprocal) was on
and made the implicit kernel about 20 % faster, but whether LLVM uses a reciprocal depends on the
code around an inlined kernel, so the same muscle step rounded differently in the compiled
MuJoCo loop than in the Python one; a result that depends on how it was compiled is not worth
that. The flags that let LLVM assume there is no NaN or inf (``nnan``, ``ninf``, and ``fast``,
which implies them) stay off too: they would remove the guards that keep NaN and inf out of the
results. Results are bitwise deterministic on one machine.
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
"""Decorator for the broadcasting NumPy ufuncs built from scalar kernels. The same fast-math
flags as :data:`kernel`: an inlined kernel is compiled with its caller's flags, so a ufunc
without them would round differently (no fused multiply-add) from the kernel it wraps."""
