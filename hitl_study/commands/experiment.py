"""Generalization experiments: ``experiment run`` and ``experiment report`` (docs/experiments.md)."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console

from hitl_study.cli import app

experiment_app = typer.Typer(help="Generalization experiments: run a sweep, report it.",
                             no_args_is_help=True)
app.add_typer(experiment_app, name="experiment")


@experiment_app.command("run")
def run(
    spec: Path = typer.Argument(..., help="Experiment spec (YAML)."),
    out: Path = typer.Option(..., "--out", help="Experiment directory (created; a rerun resumes it)."),
    backend: str = typer.Option("local", "--backend", help="Where the jobs run: local "
                                "(processes) or ray."),
    jobs: int = typer.Option(1, "--jobs", min=1, help="Parallel worker processes (or the CPUs of "
                             "a Ray instance started here)."),
    address: str = typer.Option(None, "--address", help="A running Ray cluster (with --backend "
                                "ray; --out must be on a file system its nodes share)."),
    tasks: str = typer.Option(None, "--tasks", help="Comma-separated tasks of the spec to run "
                              "(names or keys; default: all)."),
    report: bool = typer.Option(True, "--report/--no-report", help="Write DIR/report when done."),
) -> None:
    """Record, train and evaluate every job of SPEC that is not done yet, then report."""
    from hitl_study.atomic import check_output_dir
    from hitl_study.experiments.jobs import run_experiment
    from hitl_study.experiments.spec import load_experiment
    from hitl_study.workflows.backends import check_backend

    check_backend(backend, address)
    loaded = load_experiment(spec)  # bad input fails here, before anything is written
    if tasks:
        loaded = loaded.only_tasks(tasks.split(","))
    check_output_dir(out)
    console = Console(stderr=True)
    summary = run_experiment(loaded, spec.read_text(encoding="utf-8"), out, backend=backend,
                             jobs=jobs, address=address, log=console.print)
    for stage, counts in summary.items():
        console.print(f"{stage}: {counts['ran']} run, {counts['skipped']} done before")
    if report:
        _report(out, console)


@experiment_app.command("report")
def report(out: Path = typer.Argument(..., help="Experiment directory (of `experiment run`).")) -> None:
    """Success table with Wilson CIs, McNemar / Fisher tests, figures with their CSV, report.html."""
    _report(out, Console(stderr=True))


def _report(out: Path, console: Console) -> None:
    from hitl_study.experiments.report import write_report

    written = write_report(out)
    console.print(f"report: {len(written)} files in {out / 'report'}")
