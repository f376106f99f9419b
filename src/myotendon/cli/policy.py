"""The one error policy of the command line: what an exception becomes, and its exit code.

Every subcommand is a :class:`Command` (made with :func:`command`), whose invocation passes
through :func:`translate`:

- exit code **2**, a usage error: a bad option value (click's own checks, or ours raising
  :class:`click.BadParameter`), and :class:`~myotendon.errors.ParameterError` from the library
  (an input outside its domain, a malformed CSV or TOML file, a run too large for memory, an
  output folder that cannot be written or already holds the files without ``--overwrite``);
- exit code **1**, a failure while running: a simulation that diverged or has no equilibrium,
  a disk that fills up, any other error;
- exit code **0**: done.

The message is one line on stderr, ``Error: ...`` (click adds its usage lines to its own option
errors); no traceback (``-vv`` logs it at debug level). Warnings are one line each,
``warning: ...`` (``-q`` hides them).

>>> translate(ValueError("x\\n  y")).format_message(), translate(ValueError("x")).exit_code
('ValueError: x y', 1)
"""

from __future__ import annotations

import logging
import sys
import warnings
from typing import Any

import click

log = logging.getLogger("myotendon")

__all__ = ["Command", "Failure", "InputError", "command", "one_line", "one_line_warnings",
           "translate"]


class InputError(click.ClickException):
    """A usage error found in the inputs (a file, a value): ``Error: ...``, exit code 2."""

    exit_code = 2


class Failure(click.ClickException):
    """A failure while running: ``Error: ...``, exit code 1."""

    exit_code = 1


def one_line(text: object) -> str:
    """``text`` with every run of white space (newlines included) made one space."""
    return " ".join(str(text).split())


def translate(e: BaseException) -> click.ClickException:
    """The click exception (message and exit code) for an exception raised by a command."""
    from myotendon.errors import ParameterError

    if isinstance(e, click.ClickException):
        return e
    if isinstance(e, ParameterError):
        return InputError(one_line(e))
    if isinstance(e, MemoryError):
        return Failure("out of memory; record less (--every) or run shorter")
    if isinstance(e, OSError):
        where = f"{e.filename}: " if e.filename else ""
        return Failure(one_line(f"{where}{e.strerror or e}"))
    return Failure(one_line(f"{type(e).__name__}: {e}"))


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A warning as one line on stderr, ``warning: <message>`` (no file, line or source)."""
    click.echo(f"warning: {one_line(message)}", err=True)


def one_line_warnings(ctx: click.Context, *, quiet: bool) -> None:
    """For the rest of the command: every warning printed by :func:`_show_warning`, or none
    with ``quiet``; the previous handling comes back when the command ends."""
    root = ctx.find_root()
    if root.meta.get("myotendon.warnings"):
        return
    root.meta["myotendon.warnings"] = True
    root.with_resource(warnings.catch_warnings())
    warnings.showwarning = _show_warning
    if quiet:
        warnings.simplefilter("ignore")


class Command(click.Command):
    """A subcommand under the policy of this module."""

    def invoke(self, ctx: click.Context) -> Any:
        one_line_warnings(ctx, quiet=False)  # set up by the group already, unless run alone
        try:
            return super().invoke(ctx)
        except (click.ClickException, click.exceptions.Exit, click.exceptions.Abort):
            raise
        except Exception as e:
            log.debug("%s failed", ctx.command_path, exc_info=sys.exc_info())
            raise translate(e) from None


def command(name: str | None = None, **kwargs: Any):
    """``click.command`` for a subcommand under this policy (``cls=Command``); the help option
    is ``-h`` or ``--help``."""
    kwargs.setdefault("context_settings", {"help_option_names": ["-h", "--help"],
                                           "max_content_width": 100})
    return click.command(name, cls=Command, **kwargs)
