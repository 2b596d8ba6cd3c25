"""``hitl-study analyze``: from a study's exported tables to results, table, figures and report."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console

from hitl_study.cli import app


@app.command()
def analyze(
    out: Path = typer.Option(..., "--out", help="Output directory (created)."),
    data: Path | None = typer.Option(None, "--data", help="Export directory: trials and scores "
                                     "(.csv or .parquet), provenance.json."),
    trials: Path | None = typer.Option(None, "--trials", help="trials.csv or trials.parquet "
                                       "(instead of --data)."),
    scores: Path | None = typer.Option(None, "--scores", help="scores.csv or scores.parquet "
                                       "(optional)."),
    spec: Path | None = typer.Option(None, "--spec", help="Analysis spec YAML (default: the "
                                     "HITL-D study, as analysis/user_study.yaml)."),
    protocol: Path | None = typer.Option(None, "--protocol", help="Protocol YAML: methods, "
                                         "tasks, focal method and baselines from it (a --spec "
                                         "overrides what it sets)."),
    include_synthetic: bool = typer.Option(
        False, "--include-synthetic", help="Analyse synthetic (simulated) participants too; "
        "every output then says so in a banner. Without it their rows are left out."),
) -> None:
    """Repeated-measures statistics, results table, APA sentences, figures and report.html.

    OUT is replaced as a whole, atomically: it must be new, empty or an earlier analysis output.
    """
    from hitl_study.analysis import names as N
    from hitl_study.analysis.pipeline import run_analysis
    from hitl_study.analysis.sentences import synthetic_banner

    console = Console(stderr=True)
    stats = run_analysis(out, data=data, trials=trials, scores=scores, spec=spec, progress=True,
                         include_synthetic=include_synthetic, protocol=protocol)
    results = stats.results
    banner = synthetic_banner(results)
    if banner:
        console.print(f"[bold red]{banner}[/bold red]", soft_wrap=True)
    for note in results[N.SKIPPED] + results["notes"]:
        console.print(f"[yellow]note[/yellow] {note}")
    people = sorted({d["participant"] for d in results[N.DROPPED]})
    if people:
        console.print(f"[yellow]dropped[/yellow] from some tests: {', '.join(people)} "
                      f"(see {out / N.RESULTS_MD})")
    console.print(f"{results['n_participants']} participant(s) analysed; wrote {out / N.REPORT_HTML}")
