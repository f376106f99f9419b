"""``myotendon optimize``: run (or resume) a scenario's CMA-ES optimisation.

A thin shell over :func:`myotendon.optimize.optimize`, registered in the package's command
group by one line (it imports nothing of the group, so the group can change around it). Errors
follow the command line's rule: a bad scenario or option is a usage error (exit code 2), a
failure while running exits with 1; a run stopped with Ctrl-C exits with 130 and resumes with
``--resume``.
"""

from __future__ import annotations

from pathlib import Path

import click

__all__ = ["SCENARIOS", "optimize", "scenario_path"]

SCENARIOS = ("hold_arm", "walker_2006", "walker_tuned")
"""Scenarios shipped in ``myotendon/data/scenarios``, usable by name."""

_EPILOG = """
\b
Examples:
  myotendon optimize hold_arm --out results/hold_arm
  myotendon optimize my_scenario.toml --out runs/a --workers 2 --seed 3
  myotendon optimize my_scenario.toml --out runs/a --resume        # after a crash or Ctrl-C
  myotendon optimize my_scenario.toml --out runs/a --ray auto      # on a Ray cluster

\b
SCENARIO is a TOML file (see docs/optimize.md) or the name of a shipped scenario
(hold_arm, walker_2006, walker_tuned). Prints one line per generation (best, median, sigma,
evaluations per second, time left) and writes into DIR: generations.csv, evaluations.csv
(each with a JSON file of units), best.toml, state.pkl (the checkpoint, replaced after every
generation), convergence.png, the problem's figures of the best candidate and index.html.

\b
--ray local starts a private Ray runtime on this machine; --ray auto joins the cluster
Ray finds (RAY_ADDRESS, or one started by 'ray start --head' here); any other value is a
cluster address (ray://HOST:10001). The search is the same on every executor.
"""


def scenario_path(spec: str) -> Path:
    """A scenario file, or the shipped scenario of that name."""
    from importlib import resources

    p = Path(spec)
    if p.is_file() or p.suffix.lower() == ".toml":
        return p
    if spec in SCENARIOS:
        return Path(str(resources.files("myotendon.data").joinpath(f"scenarios/{spec}.toml")))
    from myotendon.optimize.problems import suggest

    raise click.BadParameter(f"{spec!r} is neither a scenario file nor a shipped scenario "
                             f"({', '.join(SCENARIOS)}){suggest(spec, SCENARIOS)}",
                             param_hint="SCENARIO")


@click.command("optimize", epilog=_EPILOG)
@click.argument("scenario", metavar="SCENARIO.toml|NAME")
@click.option("--out", "out", required=True, metavar="DIR",
              type=click.Path(file_okay=False, dir_okay=True, path_type=Path),
              help="The run's folder (created if missing; must not hold a run unless --resume).")
@click.option("--resume", is_flag=True,
              help="Continue the run in DIR from its last finished generation.")
@click.option("--ray", "ray", metavar="local|auto|ADDRESS", default=None,
              help="Evaluate on Ray instead of local worker processes.")
@click.option("--workers", type=click.IntRange(min=0), default=None,
              help="Worker processes or Ray actors (default: one per core; 0: this process).")
@click.option("--seed", type=click.IntRange(min=1), default=None,
              help="Seed of the search (default: the scenario's).")
@click.option("--generations", type=click.IntRange(min=1), default=None,
              help="Generations to run in all (default: the scenario's; raise it to go on).")
def optimize(scenario: str, out: Path, resume: bool, ray: str | None, workers: int | None,
             seed: int | None, generations: int | None) -> None:
    """Optimise a scenario's parameters with CMA-ES."""
    from myotendon.errors import ParameterError
    from myotendon.optimize import api
    from myotendon.optimize.executors import SetupError

    path = scenario_path(scenario)
    if out.exists() and not out.is_dir():
        raise click.BadParameter(f"{str(out)!r} is a file, not a folder", param_hint="'--out'")
    if ray is not None and workers == 0:
        raise click.BadParameter("--workers 0 (this process) and --ray exclude each other",
                                 param_hint="'--workers'")
    try:
        result = api.optimize(path, out, resume=resume, workers=workers, ray=ray, seed=seed,
                              generations=generations)
    except KeyboardInterrupt:
        click.echo(f"interrupted; the last finished generation is saved: resume with "
                   f"--resume --out {out}", err=True)
        raise SystemExit(130) from None
    except ParameterError as e:
        raise click.UsageError(" ".join(str(e).split())) from None
    except SetupError as e:
        raise click.ClickException(" ".join(str(e).split()).split(" Traceback")[0]) from None
    except OSError as e:
        raise click.ClickException(f"{type(e).__name__}: {e}") from None
    click.echo(f"best {result.f_best:.6g} (generation {result.best_generation}) after "
               f"{result.generations} generations, {result.evaluations} evaluations; "
               f"stopped: {result.stop}")
    for name, value in result.best.items():
        click.echo(f"  {name} = {value!r}")
    click.echo(f"wrote {out / 'best.toml'}, {out / 'index.html'} and the logs")
