"""The ``hitl-study`` command: a thin typer app; each concern adds its commands in ``commands/``.

Every command parses its options, calls library functions and prints. Bad input surfaces as a
:class:`~hitl_study.errors.UserInputError`, printed as one line on stderr with exit status 2.
"""

from __future__ import annotations

import errno
import sys
from importlib import import_module

import typer

from hitl_study import __version__
from hitl_study.errors import UserInputError

try:  # the pinned typer bundles its own click; its exceptions are not click's
    from typer._click.exceptions import ClickException, NoArgsIsHelpError, UsageError
except ImportError:  # a typer that uses the click package
    from click.exceptions import ClickException, NoArgsIsHelpError, UsageError

# OSErrors that are about the paths and disks a person gave, not bugs: one line, exit status 2.
ENVIRONMENT_ERRORS = (PermissionError, IsADirectoryError, NotADirectoryError, FileExistsError)
ENVIRONMENT_ERRNOS = (errno.ENOSPC, errno.EROFS, errno.ENAMETOOLONG, errno.EDQUOT)

app = typer.Typer(
    name="hitl-study",
    help="Run and analyse within-subject user studies of robot teleoperation methods.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)



def _print_version(value: bool) -> None:
    if value:
        typer.echo(f"hitl-study {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(False, "--version", is_eager=True, callback=_print_version,
                                 help="Print the version and exit."),
) -> None:
    """Run and analyse within-subject user studies of robot teleoperation methods."""


# Command modules, each owning one concern's commands. Imported for their decorators.
COMMAND_MODULES = (
    "hitl_study.commands.study",
    "hitl_study.commands.surveys",
    "hitl_study.commands.analysis",
    "hitl_study.commands.sim",
    "hitl_study.commands.control",
    "hitl_study.commands.policy",
    "hitl_study.commands.bench",
    "hitl_study.commands.simulate",
)

for _module in COMMAND_MODULES:
    try:
        import_module(_module)
    except ModuleNotFoundError as exc:  # a concern not built yet
        if exc.name != _module:
            raise


def _usage_line(exc: ClickException) -> str:
    """``<command>: <click's message> (see --help)``, on one line."""
    message = " ".join(exc.format_message().split())
    ctx = getattr(exc, "ctx", None)
    if ctx is None:
        return message
    path = ctx.command_path.split(" ", 1)
    command = path[1] if len(path) > 1 else path[0]
    return f"{command}: {message} (see '{ctx.command_path} --help')"


def _click_command():
    """The app as a click command; a sub-group without its command is a usage error.

    Only a bare ``hitl-study`` shows the help: a group's ``no_args_is_help`` would print the whole
    help page (typer renders it while building the exception) where one line is due.
    """
    root = typer.main.get_command(app)
    groups = [root]
    while groups:
        group = groups.pop()
        for name in group.list_commands(None):
            sub = group.get_command(None, name)
            if hasattr(sub, "list_commands"):
                sub.no_args_is_help = False
                groups.append(sub)
    return root


def main(argv: list[str] | None = None) -> int:
    """Entry point: run the app; bad input and usage errors become one line and exit status 2.

    A bare ``hitl-study`` prints the help (exit status 0); a group without its command is a usage
    error like any other.
    """
    try:
        result = _click_command().main(args=argv, standalone_mode=False, prog_name="hitl-study")
    except UserInputError as exc:
        typer.echo(f"error: {exc.one_line()}", err=True)
        return 2
    except KeyboardInterrupt:
        typer.echo("interrupted", err=True)
        return 130
    except typer.Exit as exc:
        return exc.exit_code
    except typer.Abort:
        typer.echo("aborted", err=True)
        return 1
    except NoArgsIsHelpError:  # a bare hitl-study: the help is printed already
        return 0
    except UsageError as exc:
        typer.echo(f"error: {_usage_line(exc)}", err=True)
        return 2
    except ClickException as exc:  # a file click could not open, ...
        typer.echo(f"error: {_usage_line(exc)}", err=True)
        return 2
    except OSError as exc:
        if not isinstance(exc, ENVIRONMENT_ERRORS) and exc.errno not in ENVIRONMENT_ERRNOS:
            raise
        # the environment refused a path a command was given: one line, not a traceback
        where = f"{exc.filename}: " if exc.filename else ""
        typer.echo(f"error: {where}{exc.strerror or exc}", err=True)
        return 2
    # click returns a command's exit code (typer.Exit) in non-standalone mode
    return result if isinstance(result, int) else 0


if __name__ == "__main__":
    sys.exit(main())
