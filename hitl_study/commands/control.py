"""``hitl-study controllers``: list the registered control methods, their modes and parameters."""

from __future__ import annotations

import json

import typer
from rich.console import Console
from rich.table import Table

from hitl_study.cli import app
from hitl_study.control import describe_controllers


def _format(value: object) -> str:
    if isinstance(value, tuple):
        return "(" + ", ".join(_format(v) for v in value) + ")"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


@app.command()
def controllers(
    as_json: bool = typer.Option(False, "--json", help="Print JSON instead of a table."),
) -> None:
    """List registered controllers (built-in and plugins) with their modes and parameters."""
    rows = describe_controllers()
    if as_json:
        typer.echo(json.dumps(rows, indent=2, default=list))
        return
    table = Table(title="controllers", show_lines=True)
    for column in ("name", "modes", "parameters (default)", "module"):
        table.add_column(column)
    for row in rows:
        params = "\n".join(f"{p['name']} = {_format(p['default'])}" for p in row["parameters"])
        table.add_row(
            f"[bold]{row['name']}[/bold]\n{row['description']}",
            "\n".join(f"{i}: {m}" for i, m in enumerate(row["modes"])),
            params,
            row["module"],
        )
    Console(width=160).print(table)
