"""Simulated participants: ``simulate`` (whole sessions) and ``validate-participants``."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

from hitl_study.cli import app
from hitl_study.constants import MAX_SEED
from hitl_study.types import SessionStatus


@app.command("simulate")
def simulate(
    protocol: Path = typer.Argument(..., help="Protocol YAML file."),
    participants: int = typer.Option(..., "--participants", min=1, help="Number of simulated participants (S01 ..)."),
    data: Path = typer.Option(..., "--data", help="Study data directory (created when missing)."),
    seed: int = typer.Option(0, "--seed", min=0, max=MAX_SEED, help="Seed of the participants' draws."),
    jobs: int = typer.Option(1, "--jobs", min=1, help="Parallel worker processes (local), or the "
                             "CPUs of the Ray instance started here (ray without --address)."),
    backend: str = typer.Option("local", "--backend", help="Where the sessions run: local "
                                "(processes) or ray (each session a Ray task)."),
    address: str = typer.Option(None, "--address", help="A running Ray cluster (with --backend "
                                "ray; default: start one here with --jobs CPUs)."),
) -> None:
    """Run full sessions with simulated participants (flagged synthetic); resumes unfinished ones."""
    from hitl_study.atomic import check_output_dir
    from hitl_study.study.preflight import validate_protocol
    from hitl_study.workflows.checkpoints import PolicyCheckpoints
    from hitl_study.workflows.simulation import simulate_study

    from hitl_study.workflows.backends import check_backend

    check_backend(backend, address)
    check_output_dir(data)
    # bad input fails here, before any worker or store starts
    validate_protocol(protocol, checkpoints=PolicyCheckpoints())
    sessions = simulate_study(protocol, data, participants, seed=seed, jobs=jobs, backend=backend,
                              address=address)
    console = Console(stderr=True)
    for s in sessions:
        extra = " (resumed)" if s.resumed else ""
        console.print(f"{s.participant}: {s.status}{extra}, {s.trials_run} trials, {s.seconds:.1f} s")
    if any(s.status == SessionStatus.INTERRUPTED for s in sessions):
        raise typer.Exit(3)


@app.command("validate-participants")
def validate_participants(
    seeds: int = typer.Option(20, "--seeds", min=1, help="Participants (seeds) per task x method."),
    tasks: str = typer.Option("unstack,screwdriver,shape_match", "--tasks", help="Comma-separated tasks."),
    methods: str = typer.Option("cartesian,point_and_go", "--methods", help="Comma-separated controllers."),
    timeout_s: float = typer.Option(180.0, "--timeout", help="Trial timeout, s."),
    jobs: int = typer.Option(1, "--jobs", min=1, help="Parallel worker processes."),
    familiarization: float = typer.Option(
        60.0, "--familiarization", min=0.0, max=600.0,
        help="Practice with the method before each trial, s (0: none; the study's is 60)."),
    backend: str = typer.Option("local", "--backend",
                                help="Where the trials run: local (processes) or ray."),
    address: str = typer.Option(None, "--address", help="A running Ray cluster (with --backend "
                                "ray; default: start one here with --jobs CPUs)."),
    out: Path = typer.Option(None, "--out", help="Write the per-trial rows as JSON here."),
    report: Path = typer.Option(None, "--report", help="Write a calibration report (report.md, "
                                "figures, data) against published human figures to this directory."),
) -> None:
    """Success rate, time and mode switches of simulated participants per task x method."""
    from hitl_study.workflows.validate import validate_participants as run_validation

    summary = run_validation(seeds, tasks.split(","), methods.split(","), timeout_s=timeout_s,
                             jobs=jobs, out=out, report=report, familiarization_s=familiarization,
                             backend=backend, address=address)
    table = Table(title=f"simulated participants, {seeds} seeds, {familiarization:g} s "
                  f"familiarization, timeout {timeout_s:g} s")
    for col in ("task", "method", "success_rate", "mean_time_s", "mean_switches", "mean_resets"):
        table.add_column(col)
    for r in summary:
        table.add_row(r["task"], r["method"], f"{r['success_rate']:.0%}", f"{r['mean_time_s']:.1f}",
                      f"{r['mean_switches']:.1f}", f"{r['mean_resets']:.2f}")
    Console().print(table)
