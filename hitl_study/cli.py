"""The ``hitl-study`` command: a thin typer app; each concern adds its commands in ``commands/``.

Every command parses its options, calls library functions and prints. Bad input surfaces as a
:class:`~hitl_study.errors.UserInputError`, printed as one line on stderr with exit status 2.
"""

from __future__ import annotations

import sys
from importlib import import_module

import typer

from hitl_study.errors import UserInputError

app = typer.Typer(
    name="hitl-study",
    help="Run and analyse within-subject user studies of robot teleoperation methods.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)



@app.callback()
def _root() -> None:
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


def main(argv: list[str] | None = None) -> int:
    """Entry point: run the app, turning user-input errors into one line and exit status 2."""
    try:
        result = app(args=argv, standalone_mode=False)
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
    except Exception as exc:  # click usage errors arrive here in standalone_mode=False
        # typer bundles its own copy of click, whose ClickException is not click's
        if callable(getattr(exc, "show", None)) and isinstance(getattr(exc, "exit_code", None), int):
            exc.show()
            return exc.exit_code
        raise
    # click returns a command's exit code (typer.Exit) in non-standalone mode
    return result if isinstance(result, int) else 0


if __name__ == "__main__":
    sys.exit(main())
