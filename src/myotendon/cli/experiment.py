"""``myotendon experiment NAME``: one of the classic experiments, its tables, figure and summary."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from myotendon.cli.options import (
    FORMULATION,
    FloatList,
    check_out,
    muscle_option,
    out_options,
    print_table,
    resolve_muscle_name,
    resolve_muscles,
    seconds,
    writing,
    written,
)
from myotendon.cli.policy import command

__all__ = ["experiment"]

NAMES = ("isometric", "isotonic", "isokinetic", "twitch", "tetanus", "energy")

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


def files(name: str) -> list[str]:
    """What the experiment writes into --out (globs)."""
    return [f"{name}.png", f"{name}_*.csv", f"{name}_*.json"]


def _summary_rows(result) -> tuple[list[str], list[list[Any]]]:
    keys = _PRINT_KEYS[result.name]
    per = result.summary["per_muscle"]
    return ["muscle"] + keys, [[m] + [per[m].get(k) for k in keys] for m in result.muscles]


@command()
@click.argument("name", type=click.Choice(NAMES))
@muscle_option(help="Muscles (default: all seven presets).")
@click.option("--activations", type=FloatList(0.0, 1.0, low_open=True),
              help="isometric: activations, e.g. 0.25,0.5,1 (each in (0, 1]).")
@click.option("--lengths", type=FloatList(0.45, 2.0, low_open=True, unit="l_opt"),
              help="isometric: fibre lengths in l_opt, e.g. 0.6,0.8,1,1.2 (each in (0.45, 2]).")
@click.option("--loads", type=FloatList(0.0, 1.45, unit="F_max"),
              help="isotonic: clamped loads in F_max, e.g. 0,0.5,1,1.2 (each in [0, 1.45]).")
@click.option("--speeds", type=FloatList(-1.0, 1.0, unit="v_max l_opt"),
              help="isokinetic: MTU ramp speeds in v_max l_opt, negative shortens, e.g. -0.5,0.5.")
@click.option("--pulse", type=seconds(0.0, 1.0), help="twitch: pulse duration [s], in (0, 1].")
@click.option("--stimulus", type=seconds(0.0, 60.0), help="tetanus: excitation duration [s], in (0, 60].")
@click.option("--dt", type=seconds(0.0, 1e-3), help="Time step [s], in (0, 0.001] (default: per experiment).")
@click.option("--plot-muscle", metavar="NAME", help="Muscle of the detailed panels (default VAS or the first).")
@FORMULATION
@out_options
def experiment(name: str, muscle_spec: str | None, activations, lengths, loads, speeds, pulse, stimulus,
               dt, plot_muscle, formulation: str, out: Path, overwrite: bool) -> None:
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
      myotendon experiment isotonic --muscle VAS,SOL --loads 0,0.25,0.5,1,1.2 --out results/isotonic
    """
    ms = resolve_muscles(muscle_spec)
    given = {k: v for k, v in {"activations": activations, "lengths": lengths, "loads": loads,
                               "speeds": speeds, "pulse": pulse, "stimulus": stimulus}.items() if v is not None}
    wrong = sorted(set(given) - _EXPERIMENT_OPTIONS[name])
    if wrong:
        owners = {o: e for e, opts in _EXPERIMENT_OPTIONS.items() for o in opts}
        raise click.UsageError("; ".join(f"--{o} applies to the {owners[o]} experiment, not {name}" for o in wrong))
    if "speeds" in given and 0.0 in given["speeds"]:
        raise click.BadParameter("speeds must be non-zero (in [-1, 1] v_max l_opt), got 0", param_hint="'--speeds'")
    if plot_muscle is not None:
        plot_muscle = resolve_muscle_name(plot_muscle, ms.names, "'--plot-muscle'")
    options: dict[str, Any] = dict(given, formulation=formulation)
    if dt is not None and name == "energy":
        raise click.UsageError("--dt does not apply to the energy experiment (it evaluates rates at states, "
                               "simulating nothing)")
    if dt is not None:
        options["dt"] = dt
    check_out(out, files(name), overwrite)
    from myotendon.experiments import EXPERIMENTS
    from myotendon.viz.report import write_experiment

    result = EXPERIMENTS[name](ms, **options)
    with writing(out):
        paths = write_experiment(result, out, plot_muscle)
    print_table(*_summary_rows(result))
    _print_verdict(result)
    written(paths, out)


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
