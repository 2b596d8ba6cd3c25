"""``hitl-study power``: power analysis by simulation, from a pilot or from simulated participants."""

from __future__ import annotations

from contextlib import ExitStack
from pathlib import Path

import typer
from rich.console import Console

from hitl_study.atomic import scratch_dir
from hitl_study.cli import app
from hitl_study.constants import MAX_SEED
from hitl_study.errors import UserInputError


def _grid(values: list[str], extra: list[str]) -> list[int]:
    """``--n 6 8 10``, ``--n 6,8,10`` or ``--n 6 --n 8``: the numbers after --n, as ints."""
    words = [w for v in [*values, *extra] for w in v.replace(",", " ").split()]
    try:
        return [int(w) for w in words]
    except ValueError:
        bad = next(w for w in words if not w.lstrip("-").isdigit())
        raise UserInputError(f"--n {bad!r}: expected whole numbers of participants") from None


@app.command(context_settings={"allow_extra_args": True})
def power(
    ctx: typer.Context,
    out: Path = typer.Option(..., "--out", help="Output directory (replaced as a whole)."),
    spec: Path | None = typer.Option(None, "--spec", help="Analysis spec YAML (default: the "
                                     "HITL-D study's)."),
    pilot: Path | None = typer.Option(None, "--pilot", help="Pilot export directory (as "
                                      "analyze --data)."),
    trials: Path | None = typer.Option(None, "--trials", help="Pilot trials file (instead of "
                                       "--pilot)."),
    scores: Path | None = typer.Option(None, "--scores", help="Pilot scores file (optional)."),
    n: list[str] = typer.Option(["6,8,10,12,16,20,24"], "--n", help="Participants per "
                                "simulated study: --n 6 8 10, --n 6,8,10 or --n 6 --n 8."),
    sims: int = typer.Option(1000, "--sims", help="Simulated studies per n."),
    effect_scale: float = typer.Option(1.0, "--effect-scale", help="Multiplies the pilot's "
                                       "method/task effects (not the intercept)."),
    backend: str = typer.Option("local", "--backend", help="local (processes) or ray."),
    jobs: int = typer.Option(1, "--jobs", min=1, help="Worker processes (or Ray CPUs)."),
    address: str | None = typer.Option(None, "--address", help="A running Ray cluster."),
    seed: int = typer.Option(0, "--seed", min=0, max=MAX_SEED, help="Seed of the simulations."),
    protocol: Path | None = typer.Option(None, "--protocol", help="Protocol YAML: methods, "
                                         "tasks and counterbalancing of the simulated studies."),
    include_synthetic: bool = typer.Option(False, "--include-synthetic", help="Use synthetic "
                                           "(simulated) pilot participants too."),
    simulate: Path | None = typer.Option(None, "--simulate", help="Protocol YAML: run simulated "
                                         "participants first and use them as the pilot "
                                         "(a model-based estimate)."),
    participants: int | None = typer.Option(None, "--participants", min=2, help="With "
                                            "--simulate: how many simulated participants."),
    data: Path | None = typer.Option(None, "--data", help="With --simulate: study data "
                                     "directory (default: a temporary one, removed after)."),
) -> None:
    """Power of every test of the analysis at each n, by simulating studies from a pilot.

    Writes power.json, power.csv, power.html and figures/power_curve.png|svg|csv into OUT
    (docs/power.md).
    """
    from hitl_study.analysis.power_report import MODEL_BASED
    from hitl_study.analysis.power_run import check_power_run, run_power, simulate_pilot

    ns = _grid(n, ctx.args)
    label = None
    with ExitStack() as scratch:  # a simulated pilot without --data: removed after, or next run
        if simulate is not None:
            if pilot is not None or trials is not None:
                raise UserInputError("--simulate makes the pilot: leave out --pilot and --trials")
            if participants is None:
                raise UserInputError("--simulate needs --participants N")
            protocol = protocol or simulate
            check_power_run(out, spec, ns, sims, effect_scale, backend, address, protocol)
            if data is None:
                data = scratch.enter_context(scratch_dir("hitl-power-")) / "study"
            pilot = simulate_pilot(simulate, participants, data, seed=seed, jobs=jobs,
                                   backend=backend, address=address)
            label, include_synthetic = MODEL_BASED, True
        document = run_power(out, spec=spec, pilot=pilot, trials=trials, scores=scores, ns=ns,
                             sims=sims, effect_scale=effect_scale, backend=backend, jobs=jobs,
                             address=address, seed=seed, protocol=protocol,
                             include_synthetic=include_synthetic, label=label)
    console = Console(stderr=True)
    if label:
        console.print(f"[bold red]{label}[/bold red]", soft_wrap=True)
    reached = sum(1 for r in document["smallest_n"] if r["smallest_n"] is not None)
    console.print(f"{len(document['smallest_n'])} effects, {reached} reach power 0.8 within "
                  f"n <= {max(ns)}; {document['seconds']:.1f} s; wrote {out / 'power.html'}")
