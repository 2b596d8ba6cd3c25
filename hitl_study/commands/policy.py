"""``hitl-study train``: train a HITL-D / HITL-HGD policy; ``hitl-study synthetic-demos``: test data."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console

from hitl_study.cli import app


@app.command()
def train(
    config: str = typer.Argument(..., help="Preset (hitl_d, hitl_d:thesis, hitl_hgd:fast ...) or a YAML/JSON "
                                            "policy config file."),
    demos: Path = typer.Option(..., "--demos", help="Demonstration dataset (.zarr directory)."),
    out: Path = typer.Option(..., "--out", help="Checkpoint file to write (the loss curve goes beside it)."),
    steps: int | None = typer.Option(None, help="Total optimiser steps (default: the config's)."),
    epochs: int | None = typer.Option(None, help="Passes over the training frames, instead of --steps."),
    seed: int | None = typer.Option(None, help="Seed (default: the config's)."),
    resume: bool = typer.Option(False, "--resume", help="Continue the checkpoint at --out up to --steps."),
    device: str = typer.Option("cpu", help="torch device (cpu, or cuda where there is one)."),
) -> None:
    """Train a diffusion policy from demonstrations and write its checkpoint."""
    from hitl_study.policy.presets import resolve_config
    from hitl_study.policy.training import train as train_policy

    policy_config = resolve_config(config)
    result = train_policy(policy_config, demos, out, steps=steps, epochs=epochs, seed=seed, resume=resume,
                          device=device)
    console = Console()
    console.print(
        f"trained {policy_config.method}:{policy_config.preset} on {result.frames} frames, "
        f"steps {result.start_step} -> {result.steps}, final loss {result.final_loss:.5f}, "
        f"{result.train_time_s:.1f} s"
    )
    console.print(f"wrote {result.checkpoint}, {result.loss_csv}, {result.loss_png}")


@app.command("synthetic-demos")
def synthetic_demos(
    out: Path = typer.Argument(..., help="Dataset directory to write (.zarr)."),
    episodes: int = typer.Option(1, min=1, help="Episodes."),
    steps: int = typer.Option(256, min=2, help="Steps per episode."),
    points: int = typer.Option(4096, min=16, help="Points per step."),
    seed: int = typer.Option(0, help="Seed."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing dataset."),
) -> None:
    """Write seeded synthetic demonstrations (coloured boxes set the orientation) for trying `train`."""
    from hitl_study.policy.synthetic import make_synthetic_demonstrations

    path = make_synthetic_demonstrations(out, n_episodes=episodes, steps_per_episode=steps,
                                         points_per_step=points, seed=seed, overwrite=overwrite)
    Console().print(f"wrote {path} ({episodes} episodes x {steps} steps)")
