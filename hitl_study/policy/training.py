"""Train a policy from demonstrations: AdamW, cosine warm-up schedule, EMA, resumable checkpoints.

``train(config, demos, out)`` builds the observations of the evenly subsampled demonstration steps,
fits the normalisers, and runs the denoising objective for a number of optimiser steps with a rich
progress bar. The checkpoint (see :mod:`hitl_study.policy.checkpoint`) is written every
``training.checkpoint_every`` steps and at the end, with the loss curve beside it as CSV and PNG.
A resumed run continues bit for bit where the checkpoint stopped (weights, optimiser, schedule,
EMA and the batch/noise generator are all restored).
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from diffusers.optimization import get_cosine_schedule_with_warmup
from diffusers.training_utils import EMAModel
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from hitl_study.errors import UserInputError
from hitl_study.policy import keys as K
from hitl_study.policy import rotations, training_run
from hitl_study.policy.configuration import PolicyConfig
from hitl_study.policy.dataset import Demonstrations, load_demonstrations
from hitl_study.policy.modeling import DiffusionPolicy
from hitl_study.policy.observations import build_training_set, resolve_euler_reference, resolve_task_objects
from hitl_study.policy.training_run import TrainingRun


@dataclass(frozen=True)
class TrainResult:
    """What :func:`train` produced.

    Attributes
    ----------
    checkpoint, loss_csv, loss_png : Path
    steps : int
        Optimiser steps in the checkpoint (fewer than planned after ``stop_at`` / a time budget).
    start_step : int
        Step the run started from (0, or the resumed checkpoint's step).
    final_loss : float
        Mean loss over the last (up to) 50 steps.
    train_time_s : float
        Wall time of all runs that built this checkpoint.
    frames : int
        Training frames.
    """

    checkpoint: Path
    loss_csv: Path
    loss_png: Path
    steps: int
    start_step: int
    final_loss: float
    train_time_s: float
    frames: int


def loss_paths(out_path: str | Path) -> tuple[Path, Path]:
    """CSV and PNG paths of the loss curve next to a checkpoint (``policy.pt`` -> ``policy.loss.csv``)."""
    out = Path(out_path)
    return out.with_suffix(".loss.csv"), out.with_suffix(".loss.png")


def random_rotations(n: int, bounds_deg: tuple[float, float, float], generator: torch.Generator) -> torch.Tensor:
    """``n`` rotation matrices from uniform extrinsic xyz angles within +- ``bounds_deg``."""
    u = torch.rand((n, 3), generator=generator, dtype=torch.float64) * 2 - 1
    angles = u.numpy() * np.radians(np.asarray(bounds_deg, dtype=np.float64))
    return torch.from_numpy(rotations.euler_to_matrix(angles)).float()


def rotate_sample(points: torch.Tensor, state: torch.Tensor, action: torch.Tensor, q: torch.Tensor,
                  n_objects: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Rotation simulation for HITL-HGD: rotate the scene by ``q`` (B, 3, 3) consistently.

    The centred cloud and the centroid differences (the first ``3 K`` state entries) are rotated,
    the alignment errors (rotation invariant) are kept, and the orientation label becomes ``q R``.
    """
    qt = q.transpose(1, 2)
    points = points @ qt
    diffs = state[:, : 3 * n_objects].reshape(-1, n_objects, 3) @ qt
    state = torch.cat((diffs.reshape(-1, 3 * n_objects), state[:, 3 * n_objects:]), dim=1)
    label = q @ rotations.rotation_6d_to_matrix(action)
    return points, state, rotations.matrix_to_rotation_6d(label)


def _fit_normalizers(policy: DiffusionPolicy, data: dict, generator: torch.Generator) -> None:
    state, action = data[K.OBS_STATE], data[K.ACTION]
    config = policy.config
    if config.augments_rotation:  # the fitted range must cover the rotated states and labels
        copies = 16
        q = random_rotations(copies * len(state), config.rotation_augmentation_deg, generator)
        dummy = torch.zeros((len(q), 1, 3))
        _, s_aug, a_aug = rotate_sample(dummy, state.repeat(copies, 1), action.repeat(copies, 1), q,
                                        len(config.task_objects))
        state, action = torch.cat((state, s_aug)), torch.cat((action, a_aug))
    policy.state_normalizer.fit(state)
    policy.action_normalizer.fit(action)


def _write_loss_curve(history: list[list[float]], csv_path: Path, png_path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with csv_path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["step", "loss", "lr"])
        writer.writerows(history)
    steps = np.array([h[0] for h in history])
    loss = np.array([h[1] for h in history])
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(steps, loss, lw=0.6, alpha=0.4, label="per step")
    window = max(1, min(50, len(loss) // 10))
    smooth = np.convolve(loss, np.ones(window) / window, mode="valid")
    ax.plot(steps[window - 1:], smooth, lw=1.5, label=f"mean of {window}")
    ax.set_yscale("log")
    ax.set_xlabel("optimiser step")
    ax.set_ylabel("denoising MSE")
    ax.set_title(title)
    ax.legend()
    fig.tight_layout()
    fig.savefig(png_path, dpi=120)
    plt.close(fig)


def _check_camera(config: PolicyConfig, demos) -> None:
    """The run-time camera (``camera_size``) must be the one the demonstrations were recorded with."""
    recorded = demos.attrs.get(K.ATTR_PROVENANCE, {}).get("camera")
    if config.camera_size is None or not recorded:
        return
    size = (int(recorded["width"]), int(recorded["height"]))
    if size != tuple(config.camera_size):
        raise UserInputError(f"the demonstrations were recorded at {size[0]}x{size[1]} but the policy's "
                             f"camera_size is {list(config.camera_size)}; set camera_size to match",
                             key="camera_size")


def _comparable(config_dict: dict) -> dict:
    out = json.loads(json.dumps(config_dict))
    out["training"].pop("steps", None)
    return out


def _with_planned_steps(config: PolicyConfig, frames: int, steps: int | None, epochs: int | None,
                        previous: dict | None) -> tuple[PolicyConfig, int]:
    """``config`` with ``training.steps`` set to the run's total steps, and the batch size.

    Parameters
    ----------
    config : PolicyConfig
    frames : int
        Training frames.
    steps, epochs : int, optional
        As given to :func:`train`; neither: the resumed run's plan, else ``config.training.steps``.
    previous : dict, optional
        The checkpoint being resumed.

    Returns
    -------
    config : PolicyConfig
    batch : int
        ``training.batch_size``, or all frames where there are fewer.
    """
    tc = config.training
    batch = min(tc.batch_size, frames)
    if epochs is not None:
        steps = epochs * math.ceil(frames / batch)
    if steps is None and previous is not None:
        steps = previous["config"]["training"]["steps"]  # the interrupted run's plan
    total = int(steps if steps is not None else tc.steps)
    if total <= 0:
        raise UserInputError(f"steps must be positive (got {total})", key="steps")
    return dataclasses.replace(config, training=dataclasses.replace(tc, steps=total)), batch


def _training_data(config: PolicyConfig, demos: Demonstrations, episodes: list[int] | None,
                   seed: int, show_progress: bool) -> dict[str, torch.Tensor]:
    """Point clouds, states and action labels of the training frames, as tensors.

    Seeds torch's global generator first: the model's initialisation draws from it.
    """
    torch.manual_seed(seed)
    data_np = build_training_set(config, demos, episodes=episodes, show_progress=show_progress)
    return {k: torch.from_numpy(data_np[k]) for k in (K.OBS_POINT_CLOUD, K.OBS_STATE, K.ACTION)}


def _new_run(config: PolicyConfig, demos: Demonstrations, demos_path: str | Path, out_path: Path,
             episodes: list[int] | None, seed: int, device: str, data: dict[str, torch.Tensor],
             batch: int) -> TrainingRun:
    """A fresh model (normalisers fitted), its AdamW optimiser, cosine schedule and EMA, on ``device``.

    The batch/noise generator is seeded with ``seed`` and draws the normalisers' augmentation first.
    """
    tc = config.training
    generator = torch.Generator().manual_seed(seed)
    policy = DiffusionPolicy(config)
    _fit_normalizers(policy, data, generator)
    policy.to(device)
    optimizer = torch.optim.AdamW(policy.parameters(), lr=tc.lr, betas=tc.betas, weight_decay=tc.weight_decay,
                                  fused=True)  # one kernel per step: the per-parameter loop dominates on CPU
    scheduler = get_cosine_schedule_with_warmup(optimizer, tc.warmup_steps, tc.steps)
    ema = EMAModel(policy.parameters(), decay=tc.ema_max_decay, min_decay=0.0, update_after_step=0,
                   use_ema_warmup=True, inv_gamma=1.0, power=tc.ema_power, foreach=True)
    return TrainingRun(config=config, demos=demos, demos_path=demos_path, out_path=out_path,
                       episodes=episodes, seed=seed, device=device, data=data, batch=batch, policy=policy,
                       optimizer=optimizer, scheduler=scheduler, ema=ema, generator=generator,
                       demos_hash=demos.content_hash())


def _set_up_run(config: PolicyConfig, demos_path: str | Path, out_path: str | Path, *, steps: int | None,
                epochs: int | None, seed: int | None, resume: bool, episodes: list[int] | None,
                show_progress: bool, device: str) -> TrainingRun:
    """Everything :func:`train` optimises, checked and, with ``resume``, restored (arguments as there)."""
    seed = config.seed if seed is None else int(seed)
    out_path = Path(out_path)
    demos = load_demonstrations(demos_path)
    config = resolve_task_objects(config, demos)
    _check_camera(config, demos)
    previous = training_run.load_resumable(out_path) if resume else None
    if previous is not None:
        seed = previous["provenance"]["seed"]
        episodes = previous["provenance"]["episodes"]
    config = resolve_euler_reference(config, demos, episodes)  # before the labels are computed
    if previous is not None and _comparable(previous["config"]) != _comparable(config.to_dict()):
        raise UserInputError("the checkpoint was trained with a different config", path=out_path)
    data = _training_data(config, demos, episodes, seed, show_progress)
    config, batch = _with_planned_steps(config, len(data[K.ACTION]), steps, epochs, previous)
    run = _new_run(config, demos, demos_path, out_path, episodes, seed, device, data, batch)
    if previous is not None:
        training_run.restore(run, previous)
    run.ema.to(device)
    return run


def _budget_spent(run: TrainingRun, step: int, time_budget_s: float | None) -> bool:
    """Whether step ``step`` would overrun ``time_budget_s`` (the run's first step is always run)."""
    if time_budget_s is None or step <= run.start:
        return False
    per_step = (time.perf_counter() - run.began) / (step - run.start)
    return time.perf_counter() - run.began + per_step > time_budget_s


def _optimiser_step(run: TrainingRun, step: int) -> float:
    """One optimiser step on a random (rotated, for HITL-HGD) batch; appends to the history, returns the loss."""
    config, device = run.config, run.device
    idx = torch.randint(0, run.frames, (run.batch,), generator=run.generator)
    points, state, action = (run.data[k][idx] for k in (K.OBS_POINT_CLOUD, K.OBS_STATE, K.ACTION))
    if config.augments_rotation:
        q = random_rotations(run.batch, config.rotation_augmentation_deg, run.generator)
        points, state, action = rotate_sample(points, state, action, q,
                                              len(getattr(config, "task_objects", ())))
    loss = run.policy.compute_loss(points.to(device), state.to(device), action.to(device), run.generator)
    run.optimizer.zero_grad(set_to_none=True)
    loss.backward()
    run.optimizer.step()
    run.scheduler.step()
    run.ema.step(run.policy.parameters())
    run.history.append([step + 1, float(loss.detach()), run.scheduler.get_last_lr()[0]])
    return run.history[-1][1]


def _optimise(run: TrainingRun, stop_at: int | None, time_budget_s: float | None, show_progress: bool) -> int:
    """Run the optimiser steps with a progress bar, checkpointing every ``checkpoint_every``.

    Returns the step reached; the caller writes its final checkpoint.
    """
    config, total = run.config, run.config.training.steps
    columns = (TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
               TextColumn("loss {task.fields[loss]:.4f}"), TimeRemainingColumn())
    run.policy.train()
    end = total if stop_at is None else max(run.start, min(total, int(stop_at)))
    reached = run.start
    with Progress(*columns, disable=not show_progress) as progress:
        job = progress.add_task(f"train {config.method}:{config.preset}", total=total, completed=run.start,
                                loss=float("nan"))
        for step in range(run.start, end):
            if _budget_spent(run, step, time_budget_s):
                break  # the next step would overrun the budget (at least one step is always run)
            progress.update(job, advance=1, loss=_optimiser_step(run, step))
            reached = step + 1
            if reached % config.training.checkpoint_every == 0 and reached < end:
                training_run.save(run, reached)
    return reached


def _finish(run: TrainingRun, reached: int) -> TrainResult:
    """Write the final checkpoint and the loss curve; what the run produced."""
    training_run.save(run, reached)
    csv_path, png_path = loss_paths(run.out_path)
    config = run.config
    _write_loss_curve(run.history, csv_path, png_path, f"{config.method}:{config.preset} ({run.frames} frames)")
    tail = [h[1] for h in run.history[-50:]] or [float("nan")]
    return TrainResult(checkpoint=run.out_path, loss_csv=csv_path, loss_png=png_path, steps=reached,
                       start_step=run.start, final_loss=float(np.mean(tail)),
                       train_time_s=run.wall_time_s(), frames=run.frames)


def train(
    config: PolicyConfig,
    demos_path: str | Path,
    out_path: str | Path,
    *,
    steps: int | None = None,
    epochs: int | None = None,
    seed: int | None = None,
    resume: bool = False,
    episodes: list[int] | None = None,
    show_progress: bool = True,
    device: str = "cpu",
    stop_at: int | None = None,
    time_budget_s: float | None = None,
) -> TrainResult:
    """Train ``config``'s policy on a demonstration dataset and write its checkpoint.

    Parameters
    ----------
    config : HitlDConfig or HitlHgdConfig
    demos_path : str or Path
        A dataset written by :func:`hitl_study.policy.dataset.write_demonstrations`.
    out_path : str or Path
        Checkpoint file; the loss curve goes beside it (:func:`loss_paths`).
    steps : int, optional
        Total optimiser steps (default ``config.training.steps``).
    epochs : int, optional
        Instead of ``steps``: passes over the training frames (``ceil(frames / batch)`` steps each).
    seed : int, optional
        Seeds the model initialisation, batches, noise and augmentation (default ``config.seed``;
        the observations' subset and FPS start use ``config.seed``, as at run time).
    resume : bool
        Continue the checkpoint at ``out_path`` up to ``steps`` total; its config (apart from
        ``training.steps``) and demonstrations must match.
    episodes : list of int, optional
        Train on these episodes only (the rest can be held out).
    show_progress : bool
    device : str
        torch device for the optimisation (``"cpu"``; ``"cuda"`` where one exists).
    stop_at : int, optional
        Stop (and checkpoint) after this many steps although the schedule runs to ``steps``: a run
        cut short on purpose, to be resumed.
    time_budget_s : float, optional
        Stop (and checkpoint) once this much wall time went into optimiser steps; the benchmark
        gives the thesis config the fast config's budget this way.

    Returns
    -------
    TrainResult
    """
    if steps is not None and epochs is not None:
        raise UserInputError("give steps or epochs, not both")
    run = _set_up_run(config, demos_path, out_path, steps=steps, epochs=epochs, seed=seed, resume=resume,
                      episodes=episodes, show_progress=show_progress, device=device)
    run.began = time.perf_counter()
    return _finish(run, _optimise(run, stop_at, time_budget_s, show_progress))
