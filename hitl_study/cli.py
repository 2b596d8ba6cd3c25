"""The ``hitl-study`` command: a thin typer app; each concern adds its commands in ``commands/``.

Every command parses its options, calls library functions and prints. Bad input surfaces as a
:class:`~hitl_study.errors.UserInputError`, printed as one line on stderr with exit status 2.

A command module is imported when one of its commands is looked up, not when this module is: so
``hitl-study analyze --help`` loads the analysis command alone, not PyBullet or torch through the
simulation and policy commands (docs/architecture.md).
"""

from __future__ import annotations

import errno
import sys
from importlib import import_module

import typer
from typer.core import TyperGroup

from hitl_study import __version__
from hitl_study.errors import UserInputError, WorkerError
from hitl_study.extras import missing_extra

try:  # the pinned typer bundles its own click; its exceptions are not click's
    from typer._click.exceptions import ClickException, NoArgsIsHelpError, UsageError
except ImportError:  # a typer that uses the click package
    from click.exceptions import ClickException, NoArgsIsHelpError, UsageError

# OSErrors that are about the paths and disks a person gave, not bugs: one line, exit status 2.
ENVIRONMENT_ERRORS = (PermissionError, IsADirectoryError, NotADirectoryError, FileExistsError)
ENVIRONMENT_ERRNOS = (errno.ENOSPC, errno.EROFS, errno.ENAMETOOLONG, errno.EDQUOT)

# Command name -> the module that registers it on ``app``, in the order the help lists them (each
# module's commands in module order, then the sub-command groups: typer's order when every module
# was imported up front). tests/test_cli_main.py checks it against what the modules register.
COMMANDS = {
    "run": "hitl_study.commands.study",
    "export": "hitl_study.commands.study",
    "withdraw": "hitl_study.commands.study",
    "status": "hitl_study.commands.study",
    "survey": "hitl_study.commands.surveys",
    "analyze": "hitl_study.commands.analysis",
    "power": "hitl_study.commands.power",
    "controllers": "hitl_study.commands.control",
    "train": "hitl_study.commands.policy",
    "synthetic-demos": "hitl_study.commands.policy",
    "record-demos": "hitl_study.commands.policy",
    "train-all": "hitl_study.commands.policy",
    "bench": "hitl_study.commands.bench",
    "simulate": "hitl_study.commands.simulate",
    "validate-participants": "hitl_study.commands.simulate",
    "replay": "hitl_study.commands.replay",
    "protocol": "hitl_study.commands.study",
    "tasks": "hitl_study.commands.sim",
    "experiment": "hitl_study.commands.experiment",
}
# Command modules, each owning one concern's commands (registered by their decorators on import).
COMMAND_MODULES = tuple(dict.fromkeys(COMMANDS.values()))


def _import_command_module(module: str) -> None:
    """Import one command module; a concern not built yet (the module itself missing) is skipped."""
    try:
        import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name != module:
            raise


def _no_help_without_command(command) -> None:
    """Make ``command``'s sub-groups (itself included) refuse a bare call instead of printing help."""
    groups = [command] if hasattr(command, "list_commands") else []
    while groups:
        group = groups.pop()
        group.no_args_is_help = False
        groups.extend(c for c in group.commands.values() if hasattr(c, "list_commands"))


class LazyCommandGroup(TyperGroup):
    """The root group: imports a command's module when the command is looked up.

    ``hitl-study NAME ...`` imports the module of ``NAME`` alone (:data:`COMMANDS`); listing the
    commands (the root help) or a name not in the table imports every command module. The
    click commands are built from :data:`app` once their module has registered them, exactly as
    typer builds them, so names, options, help and exit codes are those of an eager app.

    Attributes
    ----------
    strict_groups : bool
        Set by :func:`_click_command` (what :func:`main` runs): a sub-group called without its
        command is then a usage error (one line) rather than its help page.
    """

    strict_groups = False

    def _load(self, modules) -> None:
        """Import ``modules`` and add the click commands they registered to :attr:`commands`."""
        for module in modules:
            _import_command_module(module)
        built = typer.main.get_group(app).commands
        for name, command in built.items():
            self.commands.setdefault(name, command)

    def list_commands(self, ctx) -> list[str]:
        """Every command name, in :data:`COMMANDS` order (imports every command module)."""
        self._load(COMMAND_MODULES)
        return [*(n for n in COMMANDS if n in self.commands),
                *(n for n in self.commands if n not in COMMANDS)]  # a module's extra command

    def get_command(self, ctx, cmd_name: str):
        """The click command ``cmd_name`` (None when there is none), its module imported first."""
        if cmd_name not in self.commands:
            module = COMMANDS.get(cmd_name)
            self._load([module] if module else COMMAND_MODULES)
        command = self.commands.get(cmd_name)
        if command is not None and self.strict_groups:
            _no_help_without_command(command)
        return command


app = typer.Typer(
    name="hitl-study",
    help="Run and analyse within-subject user studies of robot teleoperation methods.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    cls=LazyCommandGroup,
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


def _usage_line(exc: ClickException) -> str:
    """``<command>: <click's message> (see --help)``, on one line; a range check names the
    value it refused."""
    message = " ".join(exc.format_message().split())
    errors = getattr(exc.__cause__, "errors", None)  # typer's range checks are pydantic's
    if callable(errors) and errors() and "input" in errors()[0]:
        message = f"{message}, got {errors()[0]['input']!r}"
    ctx = getattr(exc, "ctx", None)
    if ctx is None:
        return message
    path = ctx.command_path.split(" ", 1)
    command = path[1] if len(path) > 1 else path[0]
    return f"{command}: {message} (see '{ctx.command_path} --help')"


def _click_command() -> LazyCommandGroup:
    """The app as a click command; a sub-group without its command is a usage error.

    Only a bare ``hitl-study`` shows the help: a group's ``no_args_is_help`` would print the whole
    help page (typer renders it while building the exception) where one line is due. The root
    applies that to each sub-group as it loads it (:class:`LazyCommandGroup`).
    """
    root = typer.main.get_command(app)
    root.strict_groups = True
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
    except WorkerError as exc:  # not bad input; the tracebacks are in the file it names
        typer.echo(f"error: {exc}", err=True)
        return 1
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
    except ModuleNotFoundError as exc:
        line = missing_extra(exc)
        if line is None:
            raise
        typer.echo(f"error: {line}", err=True)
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
