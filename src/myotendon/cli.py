"""The ``myotendon`` command: presets, element curves, experiments, free simulations, the demo.

A thin shell over the library (STYLE-ANCHORS rule 15): each subcommand parses its options,
calls the library, writes CSV + PNG + a JSON summary into ``--out`` (through temporary names
and renames) and prints a short table. Logs go to stderr (``-v``/``-q``), results to files and
stdout. Usage errors (bad option values, unknown muscles, malformed input files) exit with
code 2; failures while running exit with code 1. Warnings (a value legal but far outside the
range of any muscle) are one line each on stderr, ``warning: ...``; ``-q`` hides them. Heavy
imports (Matplotlib, MuJoCo) happen inside the commands, so ``--help`` stays quick.

>>> from click.testing import CliRunner
>>> result = CliRunner().invoke(main, ["experiment", "--help"])
>>> result.exit_code, "isometric" in result.output
(0, True)
"""

from __future__ import annotations

import importlib
import logging
import math
import os
import sys
import time
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, ClassVar

import click

from myotendon import __version__
from myotendon.integrate import METHODS
from myotendon.mtu import FORMULATIONS

log = logging.getLogger("myotendon")

PROGRESS_SECONDS = 1.0
"""Work estimated to take longer than this [s] shows a progress bar (stderr)."""
_NS_PER_MUSCLE_STEP = 300e-9
"""Rough cost of one implicit muscle-step on this kind of machine [s], for the estimate."""


# --- the group -------------------------------------------------------------------------------


class _Group(click.Group):
    """A group whose optional commands (``run``, from :mod:`myotendon.mujoco.cli`) are imported
    only when used, and silently absent when their module is missing."""

    lazy: ClassVar[dict[str, tuple[str, str]]] = {"run": ("myotendon.mujoco.cli", "run"),
                                                  "optimize": ("myotendon.optimize.cli", "optimize")}

    def list_commands(self, ctx: click.Context) -> list[str]:
        names = set(super().list_commands(ctx))
        names.update(n for n in self.lazy if self._lazy(n) is not None)
        return sorted(names, key=_COMMAND_ORDER.get)

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        return super().get_command(ctx, name) or self._lazy(name)

    def _lazy(self, name: str) -> click.Command | None:
        if name not in self.lazy:
            return None
        module, attr = self.lazy[name]
        try:
            cmd = getattr(importlib.import_module(module), attr)
        except ImportError:
            return None
        return cmd if isinstance(cmd, click.Command) else None


_COMMAND_ORDER = {n: i for i, n in enumerate(("presets", "curves", "experiment", "simulate", "run", "optimize", "demo"))}


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.version_option(__version__, "--version", prog_name="myotendon")
@click.option("-v", "--verbose", count=True, help="More log messages on stderr (-vv: debug).")
@click.option("-q", "--quiet", count=True, help="Fewer log messages (warnings off with -q).")
def main(verbose: int, quiet: int) -> None:
    """Hill-type muscle-tendon simulation (Geyer & Herr 2010).

    \b
    Examples:
      myotendon presets
      myotendon curves --muscle SOL
      myotendon experiment isotonic --muscle VAS,SOL --out results
      myotendon simulate --muscles VAS --excitation 1 --duration 0.3
      myotendon demo --out results
    """
    level = logging.WARNING + 10 * (quiet - verbose)
    logging.basicConfig(level=max(logging.DEBUG, min(level, logging.CRITICAL)), stream=sys.stderr,
                        format="%(levelname)s %(name)s: %(message)s", force=True)
    _one_line_warnings(click.get_current_context(), quiet=quiet > 0)


# --- shared options and helpers --------------------------------------------------------------


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A warning as one line on stderr, ``warning: <message>`` (no file, line or source)."""
    click.echo(f"warning: {' '.join(str(message).split())}", err=True)


def _one_line_warnings(ctx: click.Context, *, quiet: bool) -> None:
    """For the rest of the command: every warning (a value legal but outside the range of any
    muscle, :class:`myotendon.errors.PhysicalRangeWarning`, among them) printed by
    :func:`_show_warning`, or none with ``-q``; the previous handling comes back when the
    command ends."""
    ctx.with_resource(warnings.catch_warnings())
    warnings.showwarning = _show_warning
    if quiet:
        warnings.simplefilter("ignore")


def _out_option(default: str = "results") -> Callable:
    return click.option(
        "--out", "out", default=default, show_default=True,
        type=click.Path(file_okay=False, dir_okay=True, writable=True, path_type=Path),
        help="Output folder (created if missing); files are replaced atomically.",
    )


_FORMULATION = click.option("--formulation", type=click.Choice(list(FORMULATIONS)), default="gh2010",
                            show_default=True, help="Force-balance formulation (docs/model.md §1).")


def _prepare_out(out: Path) -> Path:
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise click.BadParameter(f"cannot create folder {str(out)!r}: {e.strerror}", param_hint="'--out'")
    return out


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
                rng = f"{'(' if self.low_open else '['}{self.low:g}, {self.high:g}]"
                self.fail(f"{item} is not in the allowed range {rng}{' ' + self.unit if self.unit else ''}",
                          param, ctx)
            out.append(v)
        if not out:
            self.fail("expected at least one number", param, ctx)
        return out


def _seconds(low: float, high: float, *, low_open: bool = True) -> click.FloatRange:
    return click.FloatRange(low, high, min_open=low_open)


def _resolve_muscles(spec: str | None, hint: str, default: Sequence[str] | None = None):
    """``NAME,NAME`` (presets) or ``FILE.toml`` (all its muscles) or ``FILE.toml:NAME,NAME``."""
    from myotendon.errors import ParameterError
    from myotendon.params import unknown_muscle_message
    from myotendon.presets import geyer_herr_2010, load_muscles

    preset = geyer_herr_2010()
    if spec is None or not spec.strip():
        return preset.select(default) if default else preset
    spec = spec.strip()
    path, _, names = spec.partition(":") if ".toml:" in spec else (spec, "", "")
    if path.endswith(".toml"):
        if not Path(path).is_file():
            raise click.BadParameter(f"muscle file {path!r} does not exist", param_hint=hint)
        try:
            source = load_muscles(path)
        except ParameterError as e:
            raise click.BadParameter(str(e), param_hint=hint) from None
        if not names:
            return source
    else:
        source, names = preset, spec
    chosen = [n.strip() for n in names.split(",") if n.strip()]
    if not chosen:
        raise click.BadParameter("expected muscle names separated by commas", param_hint=hint)
    for n in chosen:
        if n not in source:
            raise click.BadParameter(unknown_muscle_message(n, source.names), param_hint=hint)
    if len(set(chosen)) != len(chosen):
        raise click.BadParameter(f"a muscle is named twice in {spec!r}", param_hint=hint)
    return source.select(chosen)


def _print_table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
    """A plain aligned table on stdout."""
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
    click.echo("  ".join(h.ljust(w) for h, w in zip(headers, widths)))
    for r in cells:
        click.echo("  ".join(c.rjust(w) if j else c.ljust(w) for j, (c, w) in enumerate(zip(r, widths))))


def _failure(e: Exception) -> click.ClickException:
    from myotendon.errors import ParameterError

    if isinstance(e, ParameterError):
        return click.UsageError(str(e))
    return click.ClickException(f"{type(e).__name__}: {e}")


def _written(paths: Sequence[Path]) -> None:
    for p in paths:
        log.info("wrote %s", p)
    click.echo(f"wrote {len(paths)} file(s) to {paths[0].parent}" if paths else "wrote nothing")


# --- presets ---------------------------------------------------------------------------------


@main.command()
@click.option("--muscles", "muscles_spec", metavar="NAME,NAME|FILE.toml",
              help="Muscles to list (default: the Geyer-Herr 2010 presets).")
@_out_option()
def presets(muscles_spec: str | None, out: Path) -> None:
    """The preset muscles and their parameters, as a table.

    Writes presets.csv (one row per muscle, SI units; its units in presets.json),
    presets.png (bars of F_max, lengths, v_max) and presets_summary.json (values, units and
    allowed ranges).

    \b
    Example:
      myotendon presets --out results
    """
    from myotendon.params import PARAM_UNITS
    from myotendon.report import write_presets

    ms = _resolve_muscles(muscles_spec, "'--muscles'")
    paths = write_presets(ms, _prepare_out(out))
    keys = ["f_max", "l_opt", "l_slack", "v_max", "w", "n", "k", "eps_ref", "tau"]
    _print_table(["muscle"] + [f"{k} [{PARAM_UNITS[k]}]" for k in keys],
                 [[m.name] + [getattr(m, k) for k in keys] for m in ms])
    _written(paths)


# --- curves ----------------------------------------------------------------------------------


@main.command()
@click.option("--muscle", "--muscles", "muscle_spec", metavar="NAME[,NAME]|FILE.toml", default="VAS",
              show_default=True, help="Muscle(s) to plot, from the presets or a TOML file.")
@_FORMULATION
@_out_option()
def curves(muscle_spec: str, formulation: str, out: Path) -> None:
    """The element curves of a muscle, plotted.

    For each muscle: curves_NAME.png (f_L, f_PE, f_BE; f_V; f_SE; the static MTU force against
    MTU length at four activations), curves_NAME.csv (the sampled curves; units in
    curves_NAME.json) and curves_NAME_summary.json (key points).

    \b
    Example:
      myotendon curves --muscle SOL --out results
    """
    from myotendon.report import curve_key_points, write_curves

    ms = _resolve_muscles(muscle_spec, "'--muscle'")
    out = _prepare_out(out)
    paths, rows = [], []
    for m in ms:
        paths += write_curves(m, out, formulation)[0]
        rows.append([m.name] + list(curve_key_points(m).values()))
    _print_table(["muscle", *curve_key_points(ms[0])], rows)
    _written(paths)


# --- experiment ------------------------------------------------------------------------------

# columns of the printed table per experiment (keys of summary["per_muscle"][name])
_PRINT_KEYS = {
    "isometric": ["max_abs_error_pct", "settle_time_max_s"],
    "isotonic": ["shortening_max_error_pct", "lengthening_max_error_pct", "v_norm_at_zero_load"],
    "isokinetic": ["peak_force_norm_lengthening", "min_force_norm_shortening", "crossings"],
    "twitch": ["a_peak", "a_peak_analytic", "a_fall_37_s", "tau_deact_s", "force_peak_norm",
               "force_time_to_peak_s", "force_half_relaxation_s"],
    "tetanus": ["a_rise_63_s", "tau_s", "a_fall_37_s", "tau_deact_s", "force_rise_10_90_s",
                "force_fall_90_10_s"],
    "energy": ["mass_kg", "wang2012_total_isometric_W", "bhargava2004_total_isometric_W",
               "umberger2010_total_isometric_W", "bhargava2004_total_fastest_shortening_W"],
}

# the options each experiment takes, beyond --muscle/--dt/--formulation
_EXPERIMENT_OPTIONS = {
    "isometric": {"activations", "lengths"},
    "isotonic": {"loads"},
    "isokinetic": {"speeds"},
    "twitch": {"pulse"},
    "tetanus": {"stimulus"},
    "energy": set(),
}


def _summary_rows(result) -> tuple[list[str], list[list[Any]]]:
    keys = _PRINT_KEYS[result.name]
    per = result.summary["per_muscle"]
    return ["muscle"] + keys, [[m] + [per[m].get(k) for k in keys] for m in result.muscles]


@main.command()
@click.argument("name", type=click.Choice(["isometric", "isotonic", "isokinetic", "twitch", "tetanus", "energy"]))
@click.option("--muscle", "--muscles", "muscle_spec", metavar="NAME[,NAME]|FILE.toml",
              help="Muscles (default: all seven presets).")
@click.option("--activations", type=FloatList(0.0, 1.0, low_open=True),
              help="isometric: activations, e.g. 0.25,0.5,1 (each in (0, 1]).")
@click.option("--lengths", type=FloatList(0.45, 2.0, low_open=True, unit="l_opt"),
              help="isometric: fibre lengths in l_opt, e.g. 0.6,0.8,1,1.2 (each in (0.45, 2]).")
@click.option("--loads", type=FloatList(0.0, 1.45, unit="F_max"),
              help="isotonic: clamped loads in F_max, e.g. 0,0.5,1,1.2 (each in [0, 1.45]).")
@click.option("--speeds", type=FloatList(-1.0, 1.0, unit="v_max l_opt"),
              help="isokinetic: MTU ramp speeds in v_max l_opt, negative shortens, e.g. -0.5,0.5.")
@click.option("--pulse", type=_seconds(0.0, 1.0), help="twitch: pulse duration [s], in (0, 1].")
@click.option("--stimulus", type=_seconds(0.0, 60.0), help="tetanus: excitation duration [s], in (0, 60].")
@click.option("--dt", type=_seconds(0.0, 1e-3), help="Time step [s], in (0, 0.001] (default: per experiment).")
@click.option("--plot-muscle", metavar="NAME", help="Muscle of the detailed panels (default VAS or the first).")
@_FORMULATION
@_out_option()
def experiment(name: str, muscle_spec: str | None, activations, lengths, loads, speeds, pulse, stimulus,
               dt, plot_muscle, formulation: str, out: Path) -> None:
    """Run one experiment: isometric, isotonic, isokinetic, twitch, tetanus or energy.

    \b
    isometric   force-length sweep at several activations (vs a f_L + f_PE)
    isotonic    quick releases to clamped loads: the force-velocity curve (vs f_V)
    isokinetic  constant-speed MTU ramps, shortening and lengthening
    twitch      a short excitation pulse: activation and force time courses
    tetanus     sustained excitation: rise and relaxation times vs tau
    energy      metabolic heat and work rates vs fibre velocity (Wang, Bhargava, Umberger)

    Writes NAME_<table>.csv (units in NAME_<table>.json), NAME.png and NAME_summary.json
    into --out and prints the per-muscle figures.

    \b
    Example:
      myotendon experiment isotonic --muscle VAS,SOL --loads 0,0.25,0.5,1,1.2 --out results
    """
    ms = _resolve_muscles(muscle_spec, "'--muscle'")
    given = {k: v for k, v in {"activations": activations, "lengths": lengths, "loads": loads,
                               "speeds": speeds, "pulse": pulse, "stimulus": stimulus}.items() if v is not None}
    wrong = sorted(set(given) - _EXPERIMENT_OPTIONS[name])
    if wrong:
        owners = {o: e for e, opts in _EXPERIMENT_OPTIONS.items() for o in opts}
        raise click.UsageError("; ".join(f"--{o} applies to the {owners[o]} experiment, not {name}" for o in wrong))
    if "speeds" in given and 0.0 in given["speeds"]:
        raise click.BadParameter("speeds must be non-zero (in [-1, 1] v_max l_opt), got 0", param_hint="'--speeds'")
    if plot_muscle is not None and plot_muscle not in ms:
        from myotendon.params import unknown_muscle_message

        raise click.BadParameter(unknown_muscle_message(plot_muscle, ms.names), param_hint="'--plot-muscle'")
    options: dict[str, Any] = dict(given, formulation=formulation)
    if dt is not None and name == "energy":
        raise click.UsageError("--dt does not apply to the energy experiment (it evaluates rates at states, "
                               "simulating nothing)")
    if dt is not None:
        options["dt"] = dt
    out = _prepare_out(out)
    from myotendon.experiments import EXPERIMENTS
    from myotendon.report import write_experiment

    try:
        result = EXPERIMENTS[name](ms, **options)
        paths = write_experiment(result, out, plot_muscle)
    except click.ClickException:
        raise
    except Exception as e:  # the library's errors, and I/O
        raise _failure(e) from e
    _print_table(*_summary_rows(result))
    _print_verdict(result)
    _written(paths)


def _print_verdict(result) -> None:
    s = result.summary
    if result.name == "isometric":
        click.echo(f"max |force - F_max (a f_L + f_PE)| = {s['max_abs_error_pct']:.3g} % of F_max "
                   f"(required <= {s['threshold_pct']:g} %): {'pass' if s['passed'] else 'FAIL'}")
    elif result.name == "isotonic":
        click.echo(f"max |load - analytic| = {s['shortening_max_error_pct']:.3g} % (shortening, required <= "
                   f"{s['shortening_threshold_pct']:g} %), {s['lengthening_max_error_pct']:.3g} % (lengthening, "
                   f"required <= {s['lengthening_threshold_pct']:g} %) of F_max: {'pass' if s['passed'] else 'FAIL'}")
    elif result.name == "isokinetic" and s["max_abs_error_pct"] is not None:
        click.echo(f"max |force - F_max f_V(v)| where the fibre passes l_opt = {s['max_abs_error_pct']:.3g} % of F_max "
                   f"({s['crossings']} of {s['ramps']} ramps)")
    elif result.name == "tetanus":
        click.echo(f"activation 63 % time vs tau: max relative deviation {s['a_rise_63_vs_tau_max_rel_dev']:.2g}; "
                   f"37 % fall vs tau_deact: {s['a_fall_37_vs_tau_deact_max_rel_dev']:.2g}")
    elif result.name == "twitch":
        click.echo(f"peak activation vs 1 - exp(-pulse/tau): max relative deviation {s['a_peak_max_rel_dev']:.2g}; "
                   f"37 % fall vs tau_deact: {s['a_fall_37_vs_tau_deact_max_rel_dev']:.2g}")


# --- simulate --------------------------------------------------------------------------------


def _is_file(spec: str | None) -> bool:
    """Whether a VALUE|FILE.csv option names a file."""
    return spec is not None and (spec.strip().lower().endswith(".csv") or os.sep in spec)


def _signal(spec: str | None, ms, t, *, option: str, quantity: str, low: float, high: float,
            low_open: bool, unit: str, default):
    """A VALUE (one number, or one per muscle separated by commas) or a FILE.csv."""
    import numpy as np

    from myotendon.errors import ParameterError
    from myotendon.io import read_signal_csv

    if spec is None:
        return default
    spec = spec.strip()
    if _is_file(spec):
        if not Path(spec).is_file():
            raise click.BadParameter(f"file {spec!r} does not exist", param_hint=option)
        try:
            return read_signal_csv(spec, ms.names, t, quantity=quantity, low=low, high=high,
                                   low_open=low_open, unit=unit)
        except ParameterError as e:
            raise click.BadParameter(str(e), param_hint=option) from None
    values = []
    for item in spec.split(","):
        try:
            v = float(item)
        except ValueError:
            raise click.BadParameter(f"{item.strip()!r} is not a number or a .csv file", param_hint=option) from None
        below = v <= low if low_open else v < low
        if not math.isfinite(v) or below or v > high:
            raise click.BadParameter(f"{quantity} must be in {'(' if low_open else '['}{low:g}, {high:g}] {unit}, "
                                     f"got {item.strip()}", param_hint=option)
        values.append(v)
    if len(values) not in (1, len(ms)):
        raise click.BadParameter(f"expected one value or {len(ms)} (one per muscle: {','.join(ms.names)}), "
                                 f"got {len(values)}", param_hint=option)
    return np.broadcast_to(np.array(values), (len(ms),)).copy()


@main.command()
@click.option("--muscles", "muscles_spec", metavar="NAME,NAME|FILE.toml", default="VAS", show_default=True,
              help="Muscles to simulate: preset names or a TOML muscle file.")
@click.option("--l-mtu", "l_mtu_spec", metavar="VALUE|FILE.csv",
              help="MTU length [m]: one value, one per muscle (comma-separated), or a CSV with a time "
                   "column and one column per muscle. Default: each muscle's l_opt + l_slack.")
@click.option("--excitation", "u_spec", metavar="VALUE|FILE.csv", default="1", show_default=True,
              help="Excitation in [0, 1]: value(s) or a CSV like --l-mtu.")
@click.option("--duration", type=_seconds(0.0, 3600.0), default=0.5, show_default=True,
              help="Simulated time [s], in (0, 3600].")
@click.option("--dt", type=_seconds(0.0, 0.01), default=1e-3, show_default=True, help="Time step [s], in (0, 0.01].")
@click.option("--method", type=click.Choice(sorted(METHODS, key=lambda m: m != "implicit")), default="implicit",
              show_default=True, help="Integration method (docs/model.md §4).")
@click.option("--every", type=click.IntRange(1), default=1, show_default=True, help="Record every k-th step.")
@_FORMULATION
@_out_option()
def simulate(muscles_spec: str, l_mtu_spec: str | None, u_spec: str, duration: float, dt: float, method: str,
             every: int, formulation: str, out: Path) -> None:
    """A free simulation under prescribed MTU length and excitation.

    The muscles start in static equilibrium at a = u(0). Writes simulate.csv (the trajectory:
    every field per muscle, SI units; its metadata and units in simulate.json), simulate.sto
    (OpenSim storage), simulate.png and simulate_summary.json, and prints final and peak
    values.

    CSV inputs have a header 'time,<muscle>,...' and are interpolated linearly onto the steps;
    their time column must cover [0, duration].

    \b
    Examples:
      myotendon simulate --muscles VAS,SOL --l-mtu 0.32,0.31 --excitation 0.5 --duration 0.3
      myotendon simulate --muscles VAS --l-mtu lengths.csv --excitation u.csv --dt 0.0005
    """
    import numpy as np

    from myotendon.errors import ParameterError
    from myotendon.simulate import check_memory, n_steps_for
    from myotendon.simulate import simulate as run
    from myotendon.trajectory import FIELDS

    ms = _resolve_muscles(muscles_spec, "'--muscles'")
    n_steps = n_steps_for(duration, dt)
    # memory, before anything is allocated: the records, and each CSV input interpolated onto
    # the step times (twice: read, then copied by simulate) with its time column
    n_csv = sum(_is_file(spec) for spec in (l_mtu_spec, u_spec))
    try:
        check_memory(n_steps, len(ms), len(FIELDS), every, every_name="--every", record_name=None,
                     extra=8 * (n_steps + 1) * (1 + 2 * n_csv * len(ms)) if n_csv else 0,
                     extra_what=f"{n_csv} CSV input(s) at the {n_steps + 1} step times")
    except ParameterError as e:
        raise click.UsageError(str(e)) from None
    t = np.arange(n_steps + 1) * dt if n_csv else None
    l_mtu = _signal(l_mtu_spec, ms, t, option="'--l-mtu'", quantity="l_mtu", low=0.0, high=10.0,
                    low_open=True, unit="m", default=ms.l_opt + ms.l_slack)
    u = _signal(u_spec, ms, t, option="'--excitation'", quantity="excitation", low=0.0, high=1.0,
                low_open=False, unit="", default=1.0)
    out = _prepare_out(out)
    show = n_steps * len(ms) * _NS_PER_MUSCLE_STEP > PROGRESS_SECONDS or method == "reference"
    try:
        tr = run(ms, duration, dt, l_mtu, u, method=method, formulation=formulation, every=every,
                 progress=show and method != "reference")
        paths = [out / "simulate.csv", out / "simulate.sto", out / "simulate.png", out / "simulate_summary.json",
                 out / "simulate.json"]
        tr.to_csv(paths[0])
        tr.to_sto(paths[1])
        from myotendon import plot
        from myotendon.io import write_json

        plot.save_figure(plot.plot_trajectory(tr), paths[2])
        per = {}
        for j, m in enumerate(ms.names):
            per[m] = {"final_a": float(tr.a[-1, j]), "final_l_ce_m": float(tr.l_ce[-1, j]),
                      "final_force_N": float(tr.f_se[-1, j]), "peak_force_N": float(tr.f_se[:, j].max()),
                      "peak_force_norm": float(tr.f_se[:, j].max() / ms.f_max[j]),
                      "min_v_ce_m_s": float(tr.v_ce[:, j].min()), "max_v_ce_m_s": float(tr.v_ce[:, j].max())}
        write_json(paths[3], {"settings": {**tr.meta, "muscles": list(ms.names), "l_mtu": l_mtu_spec,
                                           "excitation": u_spec}, "per_muscle": per})
    except click.ClickException:
        raise
    except Exception as e:
        raise _failure(e) from e
    keys = ["final_a", "final_l_ce_m", "final_force_N", "peak_force_N", "peak_force_norm"]
    _print_table(["muscle"] + keys, [[m] + [per[m][k] for k in keys] for m in ms.names])
    _written(paths)


# --- demo ------------------------------------------------------------------------------------


@main.command()
@_out_option()
@click.option("--no-arm", is_flag=True, help="Skip the MuJoCo arm model even if it is installed.")
def demo(out: Path, no_arm: bool) -> None:
    """The main job: every figure, written to --out with an index.html that explains each.

    Runs the presets table, the element curves, all five experiments for the seven preset
    muscles and, when the musculoskeletal part is installed, the MuJoCo arm model; writes CSV,
    PNG and JSON files, summary.json and index.html (open it in a browser).

    \b
    Example:
      myotendon demo --out results
    """
    from myotendon.report import build_demo

    out = _prepare_out(out)
    t0 = time.perf_counter()
    try:
        report = build_demo(out, arm=not no_arm, progress=True)
    except click.ClickException:
        raise
    except Exception as e:
        raise _failure(e) from e
    _print_table(["check", "measured", "required", "ok"], report["checks"])
    click.echo(f"{report['n_figures']} figures, {report['n_files']} files in {out} "
               f"({time.perf_counter() - t0:.1f} s); open {out / 'index.html'}")
    if report["failures"]:
        raise click.ClickException("; ".join(report["failures"]))
