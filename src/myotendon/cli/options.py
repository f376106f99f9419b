"""The options every subcommand shares, read by one set of rules, and the printing of results.

- ``--muscle`` and ``--muscles`` are one option wherever muscles are chosen
  (:func:`muscle_option`); names match exactly, or ignoring case when that names one muscle
  (:func:`resolve_muscles`).
- ``--out DIR`` (default ``results``) and ``--overwrite`` (:func:`out_options`): the folder is
  created if missing; a command replaces the files it writes only with ``--overwrite``, and
  checks that before it runs (:func:`check_out`); other files in the folder stay as they are.
- Numbers are checked against their ranges before anything runs (:class:`FloatList`,
  :func:`seconds`, :func:`values`), so a bad value is a usage error (exit code 2).
- A run's duration that is not a whole number of steps is rounded up to whole steps
  (:func:`myotendon.simulate.n_steps_for`), and the output says so (:func:`steps_note`).

>>> FloatList(0.0, 1.0).convert("0.25, 1", None, None)
[0.25, 1.0]
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import tempfile
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

import click

from myotendon.cli.policy import Failure, InputError, one_line

log = logging.getLogger("myotendon")

__all__ = ["DEFAULT_OUT", "FORMULATION", "FloatList", "check_out", "is_file", "make_out",
           "muscle_option", "out_options", "print_table", "resolve_muscle_name", "resolve_muscles",
           "seconds", "steps_note", "values", "writing", "written"]

DEFAULT_OUT = "results"
"""The output folder of every subcommand unless ``--out`` says otherwise."""

PROGRESS_SECONDS = 1.0
"""Work estimated to take longer than this [s] shows a progress bar (stderr)."""


# --- muscles ---------------------------------------------------------------------------------


def muscle_option(*, default: str | None = None, help: str, metavar: str = "NAME[,NAME]|FILE.toml"
                  ) -> Callable:
    """``--muscle`` / ``--muscles`` (one option, two spellings) into the argument ``muscle_spec``."""
    return click.option("--muscle", "--muscles", "muscle_spec", metavar=metavar, default=default,
                        show_default=default is not None, help=help)


def resolve_muscle_name(name: str, known: Sequence[str], hint: str) -> str:
    """The muscle of ``known`` that ``name`` names (exactly, or ignoring case when that is
    unambiguous), else a usage error with the known names and the nearest one."""
    from myotendon.params import match_muscle_name, unknown_muscle_message

    found = match_muscle_name(name, known)
    if found is None:
        message = unknown_muscle_message(name, known)
        twins = [k for k in known if k.casefold() == name.casefold()]
        if len(twins) > 1:
            message = f"muscle {name!r} is ambiguous ignoring case: {', '.join(twins)}; give it exactly"
        raise click.BadParameter(message, param_hint=hint)
    return found


def resolve_muscles(spec: str | None, hint: str = "'--muscle'", default: Sequence[str] | None = None):
    """``NAME,NAME`` (presets) or ``FILE.toml`` (all its muscles) or ``FILE.toml:NAME,NAME``,
    as a :class:`~myotendon.params.MuscleSet`; ``None`` gives ``default`` (or all presets)."""
    from myotendon.presets import geyer_herr_2010, load_muscles

    preset = geyer_herr_2010()
    if spec is None or not spec.strip():
        return preset.select(default) if default else preset
    spec = spec.strip()
    path, _, names = spec.partition(":") if ".toml:" in spec else (spec, "", "")
    if path.lower().endswith(".toml"):
        if not Path(path).is_file():
            raise click.BadParameter(f"muscle file {path!r} does not exist", param_hint=hint)
        source = load_muscles(path)  # a ParameterError is a usage error (the policy)
        if not names:
            return source
    else:
        source, names = preset, spec
    chosen = [resolve_muscle_name(n.strip(), source.names, hint) for n in names.split(",") if n.strip()]
    if not chosen:
        raise click.BadParameter("expected muscle names separated by commas", param_hint=hint)
    if len(set(chosen)) != len(chosen):
        raise click.BadParameter(f"a muscle is named twice in {spec!r}", param_hint=hint)
    return source.select(chosen)


FORMULATION = click.option("--formulation", type=click.Choice(["gh2010", "geyer2003"]), default="gh2010",
                           show_default=True, help="Force-balance formulation (docs/model.md §1).")


# --- numbers ---------------------------------------------------------------------------------


class FloatList(click.ParamType):
    """A comma-separated list of numbers, each in a range: ``0.25,0.5,1``."""

    name = "LIST"

    def __init__(self, low: float, high: float, *, low_open: bool = False, unit: str = ""):
        self.low, self.high, self.low_open, self.unit = low, high, low_open, unit

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> list[float]:
        if isinstance(value, (list, tuple)):
            return list(value)
        out = []
        for item in str(value).split(","):
            item = item.strip()
            try:
                v = float(item)
            except ValueError:
                self.fail(f"{item!r} is not a number (expected a comma-separated list)", param, ctx)
            below = v <= self.low if self.low_open else v < self.low
            if not math.isfinite(v) or below or v > self.high:
                self.fail(f"{item} is not in the allowed range {_range(self.low, self.high, self.low_open)}"
                          f"{' ' + self.unit if self.unit else ''}", param, ctx)
            out.append(v)
        if not out:
            self.fail("expected at least one number", param, ctx)
        return out


def _range(low: float, high: float, low_open: bool) -> str:
    return f"{'(' if low_open else '['}{low:g}, {high:g}]"


class _FiniteRange(click.FloatRange):
    """``click.FloatRange`` that refuses NaN (which passes every comparison) and infinities."""

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> float:
        v = super().convert(value, param, ctx)
        if not math.isfinite(v):
            self.fail(f"{value!r} is not a finite number", param, ctx)
        return v


def seconds(low: float, high: float, *, low_open: bool = True) -> click.FloatRange:
    """A number of seconds in ``(low, high]`` (``[low, high]`` with ``low_open=False``); NaN
    and infinities refused.

    >>> seconds(0.0, 1.0).convert("0.5", None, None)
    0.5
    """
    return _FiniteRange(low, high, min_open=low_open)


def is_file(spec: str | None) -> bool:
    """Whether a ``VALUE|FILE.csv`` option names a file."""
    return spec is not None and (spec.strip().lower().endswith(".csv") or os.sep in spec)


def values(spec: str, n: int, names: Sequence[str], *, option: str, quantity: str, low: float,
           high: float, low_open: bool, unit: str) -> list[float]:
    """One number, or one per muscle separated by commas, each in its range."""
    out = []
    for item in spec.split(","):
        try:
            v = float(item)
        except ValueError:
            raise click.BadParameter(f"{item.strip()!r} is not a number or a .csv file", param_hint=option) from None
        below = v <= low if low_open else v < low
        if not math.isfinite(v) or below or v > high:
            raise click.BadParameter(f"{quantity} must be in {_range(low, high, low_open)}"
                                     f"{' ' + unit if unit else ''}, got {item.strip()}", param_hint=option)
        out.append(v)
    if len(out) not in (1, n):
        raise click.BadParameter(f"expected one value or {n} (one per muscle: {','.join(names)}), "
                                 f"got {len(out)}", param_hint=option)
    return out


def steps_note(duration: float, dt: float, n_steps: int) -> str | None:
    """The sentence the output prints when ``duration`` is not a whole number of steps of
    ``dt`` (the run ends at ``n_steps dt``, the rule of :func:`myotendon.simulate.n_steps_for`).

    >>> steps_note(0.0155, 0.01, 2)
    'duration 0.0155 s is not a whole number of steps of 0.01 s: the run takes 2 steps, to t = 0.02 s'
    >>> steps_note(0.3, 0.1, 3) is None
    True
    """
    t_end = n_steps * dt
    if abs(t_end - duration) <= 1e-9 * max(duration, dt):
        return None
    return (f"duration {duration:g} s is not a whole number of steps of {dt:g} s: the run takes "
            f"{n_steps} steps, to t = {t_end:.10g} s")


# --- the output folder -----------------------------------------------------------------------


def out_options(f: Callable) -> Callable:
    """``--out DIR`` (default :data:`DEFAULT_OUT`) and ``--overwrite``, the same in every
    subcommand, into the arguments ``out`` and ``overwrite``."""
    f = click.option("--overwrite", is_flag=True,
                     help="Replace files of the same names already in --out (else the command "
                          "stops before running).")(f)
    return click.option("--out", "out", default=DEFAULT_OUT, show_default=True, metavar="DIR",
                        type=click.Path(path_type=Path),
                        help="Output folder, created if missing; each file is written under a "
                             "temporary name and renamed when complete.")(f)


def check_out(out: Path, patterns: Iterable[str], overwrite: bool) -> None:
    """Before a command runs: ``out`` must be a folder (or creatable) that can be written, and
    hold none of the files it writes (glob ``patterns`` relative to it) unless ``overwrite``.
    Usage errors (exit code 2) otherwise; nothing is created."""
    hint = "'--out'"
    if out.exists() and not out.is_dir():
        raise click.BadParameter(f"{str(out)!r} exists and is not a folder", param_hint=hint)
    base = out  # the folder that exists and would hold the new one
    while not base.exists() and base != base.parent:
        base = base.parent
    if not base.is_dir():
        raise click.BadParameter(f"cannot create folder {str(out)!r}: {str(base)!r} is not a folder",
                                 param_hint=hint)
    try:  # the only sure test of writing (permissions, read-only mounts, root)
        fd, probe = tempfile.mkstemp(dir=base, prefix=f".probe.{os.getpid()}.", suffix=".tmp")
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise click.BadParameter(f"cannot write into {str(base)!r}: {e.strerror}", param_hint=hint) from None
    if overwrite or not out.is_dir():
        return
    existing = sorted({p.relative_to(out).as_posix() for pat in patterns for p in out.glob(pat) if p.is_file()})
    if existing:
        more = f" and {len(existing) - 3} more" if len(existing) > 3 else ""
        raise click.BadParameter(f"{str(out)!r} already holds {', '.join(existing[:3])}{more}; pass "
                                 "--overwrite to replace them, or choose another --out", param_hint=hint)


def make_out(out: Path) -> Path:
    """Create ``out`` (and its parents) right before the first file is written."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"cannot create folder {str(out)!r}: {e.strerror}") from None
    return out


@contextlib.contextmanager
def writing(out: Path) -> Iterator[Path]:
    """Create ``out`` and write into it: a write that fails (a full disk) is a failure naming
    the folder (exit code 1); every file already complete stays, none is left half-written."""
    make_out(out)
    try:
        yield out
    except OSError as e:
        name = f" ({Path(e.filename).name})" if e.filename else ""
        raise Failure(one_line(f"cannot write into {str(out)!r}{name}: {e.strerror or e}")) from None


# --- printing --------------------------------------------------------------------------------


def print_table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
    """A plain aligned table on stdout: text left, numbers right, 4 significant digits."""
    def fmt(v: Any) -> str:
        if v is None:
            return "-"
        if isinstance(v, bool):
            return "yes" if v else "NO"
        if isinstance(v, float):
            return f"{v:.4g}"
        return str(v)

    cells = [[fmt(v) for v in row] for row in rows]
    widths = [max(len(h), *(len(r[j]) for r in cells)) if cells else len(h) for j, h in enumerate(headers)]
    click.echo("  ".join(h.ljust(w) for h, w in zip(headers, widths)).rstrip())
    for r in cells:
        click.echo("  ".join(c.rjust(w) if j else c.ljust(w) for j, (c, w) in enumerate(zip(r, widths))).rstrip())


def written(paths: Sequence[Path], out: Path) -> None:
    """``wrote N file(s) to DIR`` on stdout; each path at ``-v`` on stderr."""
    for p in paths:
        log.info("wrote %s", p)
    click.echo(f"wrote {len(paths)} file(s) to {out}" if paths else "wrote nothing")
