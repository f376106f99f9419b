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
import inspect
from pathlib import Path

import numba
from numba.extending import overload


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
"""``jit_options`` of the type-dispatched stage implementations (see :func:`seam`)."""

OUTLINED_OPTIONS = {**STAGE_OPTIONS, "_nrt": False}
"""``jit_options`` of a seam's implementations compiled as functions of their own: like the
coupled loop, without Numba's reference counting, since a seam's implementation works in the
arrays it is handed and allocates none (each array taken out of a structure would otherwise
cost an atomic increment and decrement per call)."""



def _noalias_supported() -> bool:
    """Whether the installed Numba has the ``noalias`` compiler flag :data:`NOALIAS` sets (read
    in ``numba/core/compiler.py``, ``callconv.py`` and ``options.py`` of Numba 0.68)."""
    try:
        from numba.core import cpu, options
        from numba.core.compiler import Flags
    except ImportError:  # pragma: no cover - a Numba without these modules
        return False
    version = tuple(int(x) for x in numba.__version__.split(".")[:2])
    return ((0, 68) <= version < (0, 69) and hasattr(Flags, "noalias")
            and hasattr(cpu, "CPUTargetOptions") and hasattr(options.TargetOptions, "Mapping"))


def _allow_noalias() -> dict:
    """The jit options of :data:`NOALIAS`, registering the option with Numba's CPU target
    where :func:`_noalias_supported` (nothing elsewhere: the kernels compile as they would)."""
    if not _noalias_supported():
        return {}
    from numba.core import cpu, options

    if not hasattr(cpu.CPUTargetOptions, "noalias"):
        cpu.CPUTargetOptions.noalias = options.TargetOptions.Mapping("noalias")
    return {"noalias": True}


NOALIAS = _allow_noalias()
"""Extra ``kernel`` options that mark every array argument ``noalias`` (LLVM's ``restrict``):
no two arguments share memory that the kernel writes. A loop that writes several arrays and
reads many more vectorizes only so: otherwise LLVM would have to compare every pair of them at
run time, and gives up past a few ("too many memory checks needed"). Numba has the flag
(``Flags.noalias``, which its parallel gufuncs set) but no jit option for it; this adds one
on the Numba version it was read in and is empty on others. Only for kernels whose callers
never pass overlapping arrays (the energy meter: its accumulator is its own)."""

SEAM_POLICIES = ("inline", "call")
"""How a seam's implementation enters the compiled caller (see :func:`seam`)."""


def select(registry: dict, kind, role: str):
    """The implementation registered for ``kind``'s NamedTuple class, for an ``@overload``.

    Raises Numba's ``TypingError`` naming the known kinds when ``kind`` has none (what a caller
    compiled with an unregistered kind reports).
    """
    from numba import types

    cls = getattr(kind, "instance_class", None) if isinstance(kind, types.BaseNamedTuple) else None
    if cls in registry:
        return registry[cls]
    known = ", ".join(sorted(c.__name__ for c in registry)) or "none"
    raise numba.core.errors.TypingError(f"no {role} implementation for {kind}; known: {known}")


def _typed_once_supported() -> bool:
    """Whether the installed Numba has the internals :func:`_inline_overload` relies on (read in
    ``numba/core/typing/templates.py`` and ``numba/core/dispatcher.py`` of Numba 0.68)."""
    try:
        from numba.core.typing import templates
        from numba.core.dispatcher import Dispatcher
    except ImportError:  # pragma: no cover - a Numba without these modules
        return False
    version = tuple(int(x) for x in numba.__version__.split(".")[:2])
    base = getattr(templates, "_OverloadFunctionTemplate", None)
    return ((0, 68) <= version < (0, 69) and base is not None
            and hasattr(base, "_get_jit_decorator") and hasattr(base, "generic")
            and hasattr(templates, "make_overload_template")
            and "_can_compile" in Dispatcher.get_call_template.__code__.co_names)


TYPED_ONCE = _typed_once_supported()
"""True where an inlined seam's implementation is typed once per signature and never compiled
on its own (:func:`_inline_overload`); False on a Numba whose internals differ, where inlined
seams fall back to a plain ``@overload(inline="always")``."""


def _inline_overload(func, typer, jit_options: dict) -> None:
    """``@overload(func, inline="always")(typer)``, with the implementation typed once.

    Numba (0.68, ``numba/core/typing/templates.py``) types a call of an inlined
    overload in ``_OverloadFunctionTemplate.generic``: it compiles the implementation on its own
    (``_build_impl``; the compiled function is never used, the call is inlined) and then runs
    the implementation's untyped passes and type inference to get the IR it inlines -- again on
    every visit of the call by the caller's type inference, which comes back to a call more than
    once. The template made here differs in two small ways: the implementation's dispatcher
    may not compile (its typing needs only the folded argument types, which the dispatcher
    gives without compiling), and ``generic`` keeps its answer per signature and target flags
    (the key of Numba's own cache of implementations), so the IR is built once. The inlined
    code is the same. An implementation may not use ``numba.literally`` (Numba handles it by
    compiling the implementation). Used only where :data:`TYPED_ONCE`; tested in
    ``tests/test_jit.py``.
    """
    from numba.core import targetconfig, types
    from numba.core.typing import templates

    opts = {"no_cpython_wrapper": True, "nopython": True, **jit_options}  # overload's defaults
    base = templates.make_overload_template(func, typer, opts, True, "always")

    def _get_jit_decorator(self):
        jit = base._get_jit_decorator(self)

        def never_compiling(**options):
            def wrap(pyfunc):
                disp = jit(**options)(pyfunc)
                disp._can_compile = False  # typed for inlining only, never compiled on its own
                return disp
            return wrap
        return never_compiling

    def generic(self, args, kws):
        key = (self.context, tuple(args), tuple(kws.items()), targetconfig.ConfigStack.top_or_none())
        if key not in self._typed:
            self._typed[key] = base.generic(self, args, kws)
        return self._typed[key]

    template = type(base)(base.__name__, (base,), {
        "_get_jit_decorator": _get_jit_decorator, "generic": generic, "_typed": {}})
    templates.infer(template)
    templates.infer_global(func, types.Function(template))


def seam(registry: dict, role: str, policy: str = "inline"):
    """Make the decorated stub a *seam*: a function of compiled code whose implementation is the
    one ``registry`` holds for the class of its first argument.

    A seam of a compiled loop is a stub function overloaded once (``numba.extending.overload``):
    its implementation is picked at compile time from the NamedTuple class of its first
    argument, so a loop compiles only the kinds it is called with, new kinds plug in by
    registering a plain Python function with the stub's parameters in ``registry`` (no edit of
    the loop), and the loop stays cacheable (a NamedTuple class pickles by name; a dispatcher
    passed as an argument or caught in a closure does not). Called from Python, the stub raises
    ``TypeError``. ``role`` names the seam in the error for an unregistered kind.

    ``policy`` says how the implementation enters its caller:

    ``"inline"`` (every seam of the package)
        inlined into the caller's IR (``@overload(inline="always")``), so the structures it
        is handed cost nothing to pass and LLVM optimises it with the loop around it. Numba
        on its own would compile such an implementation as a function of its own first (never
        used) and then build the IR it inlines again on every visit of the call by the caller's
        type inference, each time rerunning its own inlining of every ``inline="always"``
        kernel below it: for the implicit muscle step in the coupled loop that was most of a
        cold run's compilation (``benchmarks/compile_profile.py``). Here it is typed once per
        signature and never compiled on its own (:func:`_inline_overload`).
    ``"call"``
        compiled once as a function of its own (:data:`OUTLINED_OPTIONS`) and called; LLVM
        may still inline a small one when the caller's module is optimised. Cheaper to
        compile where one implementation serves many different loops, but a call: the
        implicit step of the six-muscle arm ran measurably slower per step called than
        inlined (``benchmarks/before_after.py``).

    Caveat: Numba's cache of a loop follows the loop's own file and the package's sources (see
    :func:`_drop_stale_caches`); a kind registered from outside the package whose code changes
    needs ``NUMBA_CACHE_DIR`` cleared, or ``cache=False``-compiled loops.

    >>> from typing import NamedTuple
    >>> class Twice(NamedTuple):
    ...     pass
    >>> def _twice(kind, x):
    ...     return 2.0 * x
    >>> @seam({Twice: _twice}, "scale")
    ... def scale(kind, x):
    ...     "``x`` scaled by ``kind`` (compiled code only)."
    >>> scale(Twice(), 1.5)
    Traceback (most recent call last):
    ...
    TypeError: scale runs inside compiled code
    """
    if policy not in SEAM_POLICIES:
        raise ValueError(f"seam policy must be one of {SEAM_POLICIES}, got {policy!r}")

    def decorate(stub):
        name = stub.__name__

        @functools.wraps(stub)
        def stand_in(*args, **kwargs):
            stub(*args, **kwargs)  # a stub may raise a TypeError of its own, with a hint
            raise TypeError(f"{name} runs inside compiled code")

        def typer(*args, **kwargs):
            return select(registry, args[0] if args else None, role)

        # the implementations must take the stub's parameters: Numba checks them against this
        typer.__signature__ = inspect.signature(stub)
        typer.__name__ = typer.__qualname__ = f"_{name}_{policy}"
        typer.__module__ = stub.__module__
        if policy == "inline" and TYPED_ONCE:
            _inline_overload(stand_in, typer, STAGE_OPTIONS)
        elif policy == "inline":
            overload(stand_in, inline="always", jit_options=STAGE_OPTIONS)(typer)
        else:
            overload(stand_in, inline="never", jit_options=OUTLINED_OPTIONS)(typer)
        stand_in.seam_registry = registry
        stand_in.seam_policy = policy
        return stand_in

    return decorate
