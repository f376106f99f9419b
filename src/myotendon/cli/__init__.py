"""The ``myotendon`` command: presets, element curves, experiments, free simulations, coupled
MuJoCo runs, the demo.

A thin shell over the library: each subcommand (a module here) parses its options with the
shared rules of :mod:`~myotendon.cli.options`, calls the library, writes through the writers of
:mod:`myotendon.viz.report` into ``--out`` and prints a short table; what an error becomes
(message, exit code 2 or 1) is the one policy of :mod:`~myotendon.cli.policy`. The group and
the table of subcommands are in :mod:`~myotendon.cli.main`; a subcommand's module is imported
only when it is used, and heavy imports (Matplotlib, MuJoCo) happen inside the commands, so
``--help`` stays quick.

>>> from click.testing import CliRunner
>>> result = CliRunner().invoke(main, ["experiment", "--help"])
>>> result.exit_code, "isometric" in result.output
(0, True)
"""

from myotendon.cli.main import COMMANDS, main

__all__ = ["COMMANDS", "main"]
