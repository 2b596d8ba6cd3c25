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
import datetime as _dt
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

from hitl_study import __version__
from hitl_study.errors import UserInputError
from hitl_study.policy import keys as K
from hitl_study.policy import rotations
from hitl_study.policy.checkpoint import load_checkpoint, save_checkpoint
from hitl_study.policy.configuration import PolicyConfig
from hitl_study.policy.dataset import load_demonstrations
from hitl_study.policy.modeling import DiffusionPolicy
from hitl_study.policy.observations import build_training_set, resolve_euler_reference, resolve_task_objects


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


def _ema_state_dict(policy: DiffusionPolicy, ema: EMAModel) -> dict:
    params = list(policy.parameters())
    ema.store(params)
    ema.copy_to(params)
    weights = {k: v.detach().clone() for k, v in policy.state_dict().items()}
    ema.restore(params)
    return weights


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


def _check_resumable(previous: dict, path: Path) -> None:
    """Refuse, as one line, a checkpoint that lacks what ``--resume`` reads."""
    provenance = previous.get("provenance")
    needed = ("seed", "episodes", "demos_sha256", "train_time_s")
    if not isinstance(provenance, dict) or any(k not in provenance for k in needed) \
            or not isinstance(previous.get("training_state"), dict) \
            or not isinstance(previous.get("loss_history"), list):
        raise UserInputError("checkpoint lacks its training state or provenance: cannot resume it",
                             path=path)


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
    seed = config.seed if seed is None else int(seed)
    out_path = Path(out_path)
    demos = load_demonstrations(demos_path)
    config = resolve_task_objects(config, demos)
    _check_camera(config, demos)
    previous = None
    if resume:
        if not out_path.exists():
            raise UserInputError("nothing to resume: no checkpoint here yet", path=out_path)
        previous = load_checkpoint(out_path)
        _check_resumable(previous, out_path)
        seed = previous["provenance"]["seed"]
        episodes = previous["provenance"]["episodes"]
    config = resolve_euler_reference(config, demos, episodes)  # before the labels are computed
    if previous is not None and _comparable(previous["config"]) != _comparable(config.to_dict()):
        raise UserInputError("the checkpoint was trained with a different config", path=out_path)
    torch.manual_seed(seed)
    data_np = build_training_set(config, demos, episodes=episodes, show_progress=show_progress)
    data = {k: torch.from_numpy(data_np[k]) for k in (K.OBS_POINT_CLOUD, K.OBS_STATE, K.ACTION)}
    frames = len(data[K.ACTION])
    tc = config.training
    batch = min(tc.batch_size, frames)
    if epochs is not None:
        steps = epochs * math.ceil(frames / batch)
    if steps is None and previous is not None:
        steps = previous["config"]["training"]["steps"]  # the interrupted run's plan
    total = int(steps if steps is not None else tc.steps)
    if total <= 0:
        raise UserInputError(f"steps must be positive (got {total})", key="steps")
    config = dataclasses.replace(config, training=dataclasses.replace(tc, steps=total))

    generator = torch.Generator().manual_seed(seed)
    policy = DiffusionPolicy(config)
    _fit_normalizers(policy, data, generator)
    policy.to(device)
    optimizer = torch.optim.AdamW(policy.parameters(), lr=tc.lr, betas=tc.betas, weight_decay=tc.weight_decay,
                                  fused=True)  # one kernel per step: the per-parameter loop dominates on CPU
    scheduler = get_cosine_schedule_with_warmup(optimizer, tc.warmup_steps, total)
    ema = EMAModel(policy.parameters(), decay=tc.ema_max_decay, min_decay=0.0, update_after_step=0,
                   use_ema_warmup=True, inv_gamma=1.0, power=tc.ema_power, foreach=True)
    history: list[list[float]] = []
    start, time_before = 0, 0.0
    demos_hash = demos.content_hash()
    if previous is not None:
        if previous["provenance"]["demos_sha256"] != demos_hash:
            raise UserInputError("the demonstrations changed since this checkpoint was trained", path=demos_path)
        state = previous["training_state"]
        policy.load_state_dict(state["model"])
        optimizer.load_state_dict(state["optimizer"])
        scheduler.load_state_dict(state["lr_scheduler"])
        ema.load_state_dict(state["ema"])
        generator.set_state(state["generator"])
        start = int(state["step"])
        if total < start:
            raise UserInputError(f"the checkpoint already has {start} steps; ask for more (got {total})",
                                 key="steps")
        history = [list(h) for h in previous["loss_history"]]
        time_before = float(previous["provenance"]["train_time_s"])
    ema.to(device)

    csv_path, png_path = loss_paths(out_path)
    began = time.perf_counter()

    def checkpoint(step: int) -> None:
        provenance = {
            "demos_path": str(Path(demos_path).resolve()), "demos_sha256": demos_hash,
            "demos_provenance": demos.attrs.get(K.ATTR_PROVENANCE, {}), "episodes": episodes,
            "frames": frames, "seed": seed, "steps": step, "package_version": __version__,
            "torch_version": str(torch.__version__), "numpy_version": str(np.__version__),
            "diffusers_version": _diffusers_version(), "device": device,
            "train_time_s": time_before + time.perf_counter() - began,
            "created_at": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        }
        cpu = lambda sd: {k: v.detach().cpu().clone() for k, v in sd.items()}  # noqa: E731
        save_checkpoint(out_path, {
            "config": config.to_dict(),
            "model": cpu(_ema_state_dict(policy, ema)),
            "training_state": {"model": cpu(policy.state_dict()), "optimizer": optimizer.state_dict(),
                               "lr_scheduler": scheduler.state_dict(), "ema": ema.state_dict(),
                               "generator": generator.get_state(), "step": step},
            "loss_history": history,
            "provenance": provenance,
        })

    n_objects = len(getattr(config, "task_objects", ()))
    columns = (TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
               TextColumn("loss {task.fields[loss]:.4f}"), TimeRemainingColumn())
    policy.train()
    end = total if stop_at is None else max(start, min(total, int(stop_at)))
    reached = start
    with Progress(*columns, disable=not show_progress) as progress:
        job = progress.add_task(f"train {config.method}:{config.preset}", total=total, completed=start,
                                loss=float("nan"))
        for step in range(start, end):
            if time_budget_s is not None and step > start:
                per_step = (time.perf_counter() - began) / (step - start)
                if time.perf_counter() - began + per_step > time_budget_s:
                    break  # the next step would overrun the budget (at least one step is always run)
            idx = torch.randint(0, frames, (batch,), generator=generator)
            points, state, action = (data[k][idx] for k in (K.OBS_POINT_CLOUD, K.OBS_STATE, K.ACTION))
            if config.augments_rotation:
                q = random_rotations(batch, config.rotation_augmentation_deg, generator)
                points, state, action = rotate_sample(points, state, action, q, n_objects)
            loss = policy.compute_loss(points.to(device), state.to(device), action.to(device), generator)
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            scheduler.step()
            ema.step(policy.parameters())
            history.append([step + 1, float(loss.detach()), scheduler.get_last_lr()[0]])
            progress.update(job, advance=1, loss=history[-1][1])
            reached = step + 1
            if reached % tc.checkpoint_every == 0 and reached < end:
                checkpoint(reached)
    checkpoint(reached)
    _write_loss_curve(history, csv_path, png_path, f"{config.method}:{config.preset} ({frames} frames)")
    tail = [h[1] for h in history[-50:]] or [float("nan")]
    return TrainResult(checkpoint=out_path, loss_csv=csv_path, loss_png=png_path, steps=reached,
                       start_step=start, final_loss=float(np.mean(tail)),
                       train_time_s=time_before + time.perf_counter() - began, frames=frames)


def _diffusers_version() -> str:
    import diffusers

    return diffusers.__version__
