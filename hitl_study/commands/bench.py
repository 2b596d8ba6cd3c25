"""``hitl-study bench``: run every concern's benchmarks and write their figures as JSON."""

from __future__ import annotations

import json
import platform
from importlib import import_module
from pathlib import Path

import typer
from rich.console import Console

from hitl_study import __version__
from hitl_study.atomic import write_json_atomic
from hitl_study.errors import UserInputError
from hitl_study.cli import app

# Each module exposes ``run_benchmarks(quick: bool) -> dict`` of named figures.
BENCH_MODULES = {
    "analysis": "hitl_study.analysis.bench",
    "sim": "hitl_study.sim.bench",
    "policy": "hitl_study.policy.bench",
    "trials": "hitl_study.workflows.bench",
    "demos": "hitl_study.workflows.demo_bench",
    "study": "hitl_study.workflows.study_bench",
}
#: sections run only when named in ``--only``: the full simulated study takes about half an hour
OPT_IN = frozenset({"study"})


def selected_sections(only: list[str]) -> list[str]:
    """The sections ``--only`` names (comma-separated or repeated), else every one not opt-in.

    Raises
    ------
    UserInputError
        A name that is no section.
    """
    names = [name.strip() for item in only for name in item.split(",") if name.strip()]
    unknown = [name for name in names if name not in BENCH_MODULES]
    if unknown:
        raise UserInputError(f"--only {unknown[0]!r}: expected one of {', '.join(BENCH_MODULES)}")
    return [s for s in BENCH_MODULES if (s in names if names else s not in OPT_IN)]


@app.command()
def bench(
    out: Path = typer.Option(Path("bench.json"), help="JSON file for the figures."),
    only: list[str] = typer.Option([], help="Run only these sections (analysis, sim, policy, trials, demos, "
                                   "study; repeat the option or separate them with commas). Without it, "
                                   "every section but study (the 12-participant study, ~30 min)."),
    quick: bool = typer.Option(False, help="Fewer repetitions (a smoke run)."),
) -> None:
    """Measure speed figures (side by side where they compare) and write them as JSON."""
    from hitl_study.atomic import check_output_file

    check_output_file(out, "a JSON file")  # before the benchmarks, not after them
    sections = selected_sections(only)
    console = Console(stderr=True)
    results: dict = {"version": __version__, "machine": platform.platform(), "sections": {}}
    for section in sections:
        module_name = BENCH_MODULES[section]
        try:
            module = import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name != module_name:
                raise
            continue
        console.print(f"[bold]bench[/bold] {section} ...")
        results["sections"][section] = module.run_benchmarks(quick=quick)
    write_json_atomic(out, results)
    console.print_json(json.dumps(results))
    console.print(f"wrote {out}")
