"""``myotendon demo``: every figure, with an ``index.html`` that explains each."""

from __future__ import annotations

import time
from pathlib import Path

import click

from myotendon.cli import curves as curves_cmd
from myotendon.cli import experiment as experiment_cmd
from myotendon.cli import presets as presets_cmd
from myotendon.cli import run as run_cmd
from myotendon.cli.options import check_out, out_options, print_table, writing
from myotendon.cli.policy import Failure, command

__all__ = ["demo"]


def files(arm: bool, walker: bool = True) -> list[str]:
    """What the demo writes into --out (globs)."""
    from myotendon.viz.arm_demo import ARM_VIDEOS
    from myotendon.viz.report import WALKER_FILES, WALKER_VIDEOS

    names = ["index.html", "summary.json", *presets_cmd.FILES, *curves_cmd.files(["VAS", "SOL"])]
    names += [g for e in experiment_cmd.NAMES for g in experiment_cmd.files(e)]
    names += [f"arm/{g}" for g in (*run_cmd.FILES, *ARM_VIDEOS)] if arm else []
    return names + ([f"walker/{g}" for g in (*WALKER_FILES, *WALKER_VIDEOS)] if walker else [])


@command()
@out_options
@click.option("--no-arm", is_flag=True, help="Skip the MuJoCo arm model.")
@click.option("--no-walker", is_flag=True, help="Skip the reflex walker.")
def demo(out: Path, overwrite: bool, no_arm: bool, no_walker: bool) -> None:
    """The main job: every figure, written to --out with an index.html that explains each.

    Runs the presets table, the element curves, all five experiments for the seven preset
    muscles, the MuJoCo planar arm (written into --out/arm as 'myotendon run' writes a run)
    and 10 s of the Geyer & Herr 2010 reflex walker (into --out/walker as 'myotendon walk'
    writes a walk: gait figures, metrics, cost of transport); writes CSV, PNG and JSON files,
    summary.json and index.html (open it in a browser).

    \b
    Example:
      myotendon demo --out results
    """
    from myotendon.viz.report import build_demo

    check_out(out, files(not no_arm, not no_walker), overwrite)
    t0 = time.perf_counter()
    with writing(out):
        report = build_demo(out, arm=not no_arm, progress=True, walker=not no_walker)
    print_table(["check", "measured", "required", "ok"], report["checks"])
    click.echo(f"{report['n_figures']} figures, {report['n_files']} files in {out} "
               f"({time.perf_counter() - t0:.1f} s); open {out / 'index.html'}")
    if report["failures"]:
        raise Failure("; ".join(report["failures"]))
