"""``hitl-study train``: train a HITL-D / HITL-HGD policy; ``hitl-study synthetic-demos``: test data."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console

from hitl_study.constants import MAX_SEED
from hitl_study.cli import app


@app.command()
def train(
    config: str = typer.Argument(..., help="Preset (hitl_d, hitl_d:thesis, hitl_hgd:fast ...) or a YAML/JSON "
                                            "policy config file."),
    demos: Path = typer.Option(..., "--demos", help="Demonstration dataset (.zarr directory)."),
    out: Path = typer.Option(..., "--out", help="Checkpoint file to write (the loss curve goes beside it)."),
    steps: int | None = typer.Option(None, help="Total optimiser steps (default: the config's)."),
    epochs: int | None = typer.Option(None, help="Passes over the training frames, instead of --steps."),
    seed: int | None = typer.Option(None, min=0, max=MAX_SEED, help="Seed (default: the config's)."),
    resume: bool = typer.Option(False, "--resume", help="Continue the checkpoint at --out up to --steps."),
    device: str = typer.Option("cpu", help="torch device (cpu, or cuda where there is one)."),
) -> None:
    """Train a diffusion policy from demonstrations and write its checkpoint."""
    from hitl_study.atomic import check_output_file

    check_output_file(out, "a checkpoint file")  # before training, not at the first checkpoint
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
    seed: int = typer.Option(0, min=0, max=MAX_SEED, help="Seed."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing dataset."),
) -> None:
    """Write seeded synthetic demonstrations (coloured boxes set the orientation) for trying `train`."""
    from hitl_study.atomic import check_output_dir
    from hitl_study.policy.synthetic import make_synthetic_demonstrations

    check_output_dir(out)
    path = make_synthetic_demonstrations(out, n_episodes=episodes, steps_per_episode=steps,
                                         points_per_step=points, seed=seed, overwrite=overwrite)
    Console().print(f"wrote {path} ({episodes} episodes x {steps} steps)")


@app.command("record-demos")
def record_demos(
    task: str = typer.Argument(..., help="Task to demonstrate (hitl-study tasks lists them)."),
    episodes: int = typer.Option(3, "--episodes", min=1, help="Successful episodes to keep."),
    out: Path = typer.Option(..., "--out", help="Dataset directory to write (.zarr)."),
    input_: str = typer.Option("simulated", "--input", help="simulated (scripted demonstrator) or gamepad."),
    seed: int = typer.Option(0, "--seed", min=0, max=MAX_SEED, help="First layout seed; S, S+1, ... are tried."),
    region: str = typer.Option("id", "--region", help="Layout region: id (in distribution) or ood (its border)."),
    param: list[str] = typer.Option([], "--param", help="Task parameter KEY=VALUE, repeatable "
                                                        "(pick_place's variant: --param objects=tape_box)."),
    frames: int = typer.Option(256, "--frames", min=2, help="Stored steps per episode (256 HITL-D, 1024 HGD)."),
    max_attempts: int | None = typer.Option(None, "--max-attempts", help="Seeds to try (default 10 x episodes)."),
    keep_failed: bool = typer.Option(False, "--keep-failed", help="Fill up with the longest failed attempts."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing dataset."),
) -> None:
    """Record demonstrations (two passes: run, then replay rendering only the stored frames)."""
    from hitl_study.atomic import check_output_dir

    check_output_dir(out)
    from hitl_study.config import parse_key_values
    from hitl_study.workflows.recording import record_demonstrations

    result = record_demonstrations(task, out, episodes, seed=seed, frames=frames, source=input_,
                                   max_attempts=max_attempts, keep_failed=keep_failed, overwrite=overwrite,
                                   region=region, task_params=parse_key_values(param, "--param"))
    console = Console()
    for e in result.episodes:
        note = "" if e.success else " (failed attempt, kept up to its first reset)"
        console.print(f"seed {e.seed}: {e.ticks} ticks ({e.time_s:.1f} s), {len(e.frames)} frames stored{note}")
    if result.rejected:
        console.print("failed seeds (not kept): " + ", ".join(f"{r['seed']} ({r['reason']})"
                                                           for r in result.rejected))
    console.print(f"wrote {result.path} ({len(result.episodes)} episodes) in {result.wall_s:.1f} s; "
                  "every replay matched its first pass")


def _int_list(text: str, option: str) -> tuple[int, ...]:
    """``"1,2"`` -> (1, 2); a one-line UserInputError naming the option otherwise."""
    from hitl_study.errors import UserInputError

    try:
        return tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise UserInputError(f"{option} {text!r}: expected comma-separated layout seeds (integers)") from None


@app.command("train-all")
def train_all_command(
    out: Path = typer.Option(Path("policies"), "--out", help="Folder of the checkpoints."),
    episodes: int = typer.Option(3, "--episodes", min=1,
                                 help="Training episodes per task on the study layout (seed 0)."),
    extra_layouts: str = typer.Option("", "--extra-layouts",
                                      help="Comma-separated layout seeds of one more training episode each."),
    steps: int = typer.Option(700, "--steps", min=1, help="Optimiser steps per policy (the schedule's length)."),
    time_budget_s: float = typer.Option(170.0, "--time-budget-s", help="Wall-clock cap per training run."),
    methods: str = typer.Option("hitl_d", "--methods", help="Comma-separated: hitl_d, hitl_hgd."),
    tasks: str = typer.Option("unstack,screwdriver,shape_match", "--tasks", help="Comma-separated tasks."),
    frames: int | None = typer.Option(None, "--frames", help="Stored frames per episode (default 256)."),
    held_out: bool = typer.Option(True, "--held-out/--no-held-out",
                                  help="Record two held-out episodes (study layout by another expert draw, "
                                       "another layout) and report the errors on them."),
    force: bool = typer.Option(False, "--force", help="Retrain policies that exist."),
) -> None:
    """Record demonstrations and train the fast policies a protocol needs (stage 1: hitl_d x 3 tasks)."""
    from hitl_study.atomic import check_output_dir

    check_output_dir(out)  # before minutes of recording and training
    from hitl_study.workflows.train_all import train_all

    console = Console()
    train_all(out, methods=tuple(m.strip() for m in methods.split(",") if m.strip()),
              tasks=tuple(t.strip() for t in tasks.split(",") if t.strip()), episodes=episodes,
              extra_layouts=_int_list(extra_layouts, "--extra-layouts"),
              held_out=held_out, steps=steps, time_budget_s=time_budget_s, frames=frames, force=force,
              log=console.print)
