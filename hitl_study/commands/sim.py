"""``hitl-study tasks``: list the simulated tasks; ``hitl-study tasks preview``: render a layout."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console

from hitl_study.constants import MAX_SEED
from hitl_study.cli import app
from hitl_study.errors import UserInputError

tasks_app = typer.Typer(help="Simulated tasks: list them, preview their layouts.",
                        invoke_without_command=True, no_args_is_help=False)
app.add_typer(tasks_app, name="tasks")


@tasks_app.callback()
def tasks(ctx: typer.Context) -> None:
    """List the registered tasks and their objects (without a sub-command)."""
    if ctx.invoked_subcommand is not None:
        return
    from hitl_study.errors import UserInputError
    from hitl_study.registry import TASKS

    if TASKS.missing_extra_hint():
        raise UserInputError(TASKS.missing_extra_hint())
    console = Console()
    for name in TASKS.names():
        cls = TASKS.get(name)
        objects = ", ".join(getattr(cls, "prompts", {}))
        summary = (cls.__doc__ or "").strip().splitlines()[0] if cls.__doc__ else ""
        console.print(f"[bold]{name}[/bold]  {summary}  [dim]objects: {objects}[/dim]")


@tasks_app.command()
def preview(
    task: str = typer.Argument(..., help="Task name (see `hitl-study tasks`)."),
    seed: int = typer.Option(0, min=0, max=MAX_SEED, help="Layout seed."),
    region: str = typer.Option("id", help="Layout region: id (in-distribution) or ood (border)."),
    out: Path = typer.Option(Path("scene.png"), help="PNG to write; the layout JSON goes beside it."),
    param: list[str] = typer.Option([], "--param", help="Task parameter KEY=VALUE, repeatable "
                                                        "(pick_place's variant: --param objects=tape_box)."),
) -> None:
    """Render the camera view and a top view of one layout (PNG + JSON)."""
    from hitl_study.sim.preview import render_preview

    from hitl_study.atomic import check_output_file
    from hitl_study.config import parse_key_values

    if out.suffix.lower() != ".png":
        raise UserInputError(f"--out {out}: expected a .png file name")
    check_output_file(out, "a .png file")
    data = render_preview(task, out, seed=seed, region=region, task_params=parse_key_values(param, "--param"))
    Console().print(f"wrote {data['png']} and {data['json']}")
