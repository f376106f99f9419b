"""The ``myotendon`` group: logging, warnings, and the table of subcommands.

A subcommand is a module of this package with a :func:`myotendon.cli.policy.command`; it joins
the group by a line in :data:`COMMANDS` (name -> module and attribute), and is imported only when
it is listed or run.
"""

from __future__ import annotations

import importlib
import logging
import sys
from typing import ClassVar

import click

from myotendon import __version__
from myotendon.cli.policy import one_line_warnings

COMMANDS: dict[str, tuple[str, str]] = {
    "presets": ("myotendon.cli.presets", "presets"),
    "curves": ("myotendon.cli.curves", "curves"),
    "experiment": ("myotendon.cli.experiment", "experiment"),
    "simulate": ("myotendon.cli.simulate", "simulate"),
    "run": ("myotendon.cli.run", "run"),
    "walk": ("myotendon.walker.cli", "walk"),
    "view": ("myotendon.cli.view", "view"),
    "optimize": ("myotendon.optimize.cli", "optimize"),
    "import": ("myotendon.cli.import_model", "import_model"),
    "demo": ("myotendon.cli.demo", "demo"),
}
"""Subcommand name -> (module, attribute), in the order ``--help`` lists them."""


class _Group(click.Group):
    """A group whose subcommands (:data:`COMMANDS`) are imported when used; one whose module
    cannot be imported (an optional dependency missing) is left out of the list, and says why
    when it is asked for."""

    lazy: ClassVar[dict[str, tuple[str, str]]] = COMMANDS

    def list_commands(self, ctx: click.Context) -> list[str]:
        names = [n for n in self.lazy if self._load(n)[0] is not None]
        return names + sorted(set(super().list_commands(ctx)) - set(names))

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        found = super().get_command(ctx, name)
        if found is not None or name not in self.lazy:
            return found
        cmd, why = self._load(name)
        if cmd is None:
            ctx.fail(f"the {name!r} command is not available: {why}")
        return cmd

    def _load(self, name: str) -> tuple[click.Command | None, str]:
        module, attr = self.lazy[name]
        try:
            cmd = getattr(importlib.import_module(module), attr)
        except ImportError as e:
            return None, str(e)
        return (cmd, "") if isinstance(cmd, click.Command) else (None, f"{module}.{attr} is not a command")


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.version_option(__version__, "--version", prog_name="myotendon")
@click.option("-v", "--verbose", count=True, help="More log messages on stderr (-vv: debug).")
@click.option("-q", "--quiet", count=True, help="Fewer log messages (warnings off with -q).")
def main(verbose: int, quiet: int) -> None:
    """Hill-type muscle-tendon simulation (Geyer & Herr 2010).

    Every subcommand writes into --out (default: results), replaces files there only with
    --overwrite, and exits with 0 when done, 2 for a usage error (a bad option, input file
    or output folder) and 1 for a failure while running.

    \b
    Examples:
      myotendon presets
      myotendon curves --muscle SOL --out results/curves
      myotendon experiment isotonic --muscle VAS,SOL --out results/isotonic
      myotendon simulate --muscle VAS --activation 0.01 --excitation 1 --duration 0.3
      myotendon run planar_arm --excitation 0.2 --duration 2 --out results/planar_arm
      myotendon import arm26.osim --out results/arm26
      myotendon demo --out results
    """
    level = logging.WARNING + 10 * (quiet - verbose)
    logging.basicConfig(level=max(logging.DEBUG, min(level, logging.CRITICAL)), stream=sys.stderr,
                        format="%(levelname)s %(name)s: %(message)s", force=True)
    one_line_warnings(click.get_current_context(), quiet=quiet > 0)
