"""The state of one :func:`~hitl_study.policy.training.train` run, and its checkpoint.

:class:`TrainingRun` holds what a run optimises (model, AdamW, cosine schedule, EMA, the
batch/noise generator) with its inputs and loss history. :func:`load_resumable` and
:func:`restore` continue a checkpoint bit for bit; :func:`save` writes one (see
:mod:`hitl_study.policy.checkpoint`): the EMA weights for inference, the training state for
``--resume``, the loss history and the provenance.
"""

from __future__ import annotations

import datetime as _dt
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from diffusers.training_utils import EMAModel

from hitl_study import __version__
from hitl_study.errors import UserInputError
from hitl_study.policy import keys as K
from hitl_study.policy.checkpoint import load_checkpoint, save_checkpoint
from hitl_study.policy.configuration import PolicyConfig
from hitl_study.policy.dataset import Demonstrations
from hitl_study.policy.modeling import DiffusionPolicy


@dataclass
class TrainingRun:
    """One training run: its inputs, its optimisation state and its loss history.

    ``config.training.steps`` is the planned total; ``start`` the step it begins at (a resumed
    checkpoint's), ``time_before`` the wall time of the runs before it and ``began`` the
    ``perf_counter`` at which its optimisation started.
    """

    config: PolicyConfig
    demos: Demonstrations
    demos_path: str | Path
    out_path: Path
    episodes: list[int] | None
    seed: int
    device: str
    data: dict[str, torch.Tensor]
    batch: int
    policy: DiffusionPolicy
    optimizer: torch.optim.Optimizer
    scheduler: torch.optim.lr_scheduler.LambdaLR
    ema: EMAModel
    generator: torch.Generator
    demos_hash: str
    history: list[list[float]] = field(default_factory=list)
    start: int = 0
    time_before: float = 0.0
    began: float = 0.0

    @property
    def frames(self) -> int:
        """Training frames."""
        return len(self.data[K.ACTION])

    def wall_time_s(self) -> float:
        """Wall time of all runs that built this checkpoint, up to now."""
        return self.time_before + time.perf_counter() - self.began


def _check_resumable(previous: dict, path: Path) -> None:
    """Refuse, as one line, a checkpoint that lacks what ``--resume`` reads."""
    provenance = previous.get("provenance")
    needed = ("seed", "episodes", "demos_sha256", "train_time_s")
    if not isinstance(provenance, dict) or any(k not in provenance for k in needed) \
            or not isinstance(previous.get("training_state"), dict) \
            or not isinstance(previous.get("loss_history"), list):
        raise UserInputError("checkpoint lacks its training state or provenance: cannot resume it",
                             path=path)


def load_resumable(out_path: Path) -> dict:
    """The checkpoint at ``out_path`` that ``resume=True`` continues, checked to be resumable."""
    if not out_path.exists():
        raise UserInputError("nothing to resume: no checkpoint here yet", path=out_path)
    previous = load_checkpoint(out_path)
    _check_resumable(previous, out_path)
    return previous


def restore(run: TrainingRun, previous: dict) -> None:
    """Load a resumed checkpoint's weights, optimiser, schedule, EMA, generator and loss history.

    Raises
    ------
    UserInputError
        The demonstrations changed since, or the checkpoint has more steps than ``run`` plans.
    """
    if previous["provenance"]["demos_sha256"] != run.demos_hash:
        raise UserInputError("the demonstrations changed since this checkpoint was trained",
                             path=run.demos_path)
    state = previous["training_state"]
    run.policy.load_state_dict(state["model"])
    run.optimizer.load_state_dict(state["optimizer"])
    run.scheduler.load_state_dict(state["lr_scheduler"])
    run.ema.load_state_dict(state["ema"])
    run.generator.set_state(state["generator"])
    run.start = int(state["step"])
    total = run.config.training.steps
    if total < run.start:
        raise UserInputError(f"the checkpoint already has {run.start} steps; ask for more (got {total})",
                             key="steps")
    run.history = [list(h) for h in previous["loss_history"]]
    run.time_before = float(previous["provenance"]["train_time_s"])


def _ema_state_dict(policy: DiffusionPolicy, ema: EMAModel) -> dict:
    """The model's weights with the EMA's averages in place of its own (which are left as they were)."""
    params = list(policy.parameters())
    ema.store(params)
    ema.copy_to(params)
    weights = {k: v.detach().clone() for k, v in policy.state_dict().items()}
    ema.restore(params)
    return weights


def _diffusers_version() -> str:
    import diffusers

    return diffusers.__version__


def save(run: TrainingRun, step: int) -> None:
    """Write the checkpoint of ``run`` at ``step``: EMA weights, training state, losses, provenance."""
    provenance = {
        "demos_path": str(Path(run.demos_path).resolve()), "demos_sha256": run.demos_hash,
        "demos_provenance": run.demos.attrs.get(K.ATTR_PROVENANCE, {}), "episodes": run.episodes,
        "frames": run.frames, "seed": run.seed, "steps": step, "package_version": __version__,
        "torch_version": str(torch.__version__), "numpy_version": str(np.__version__),
        "diffusers_version": _diffusers_version(), "device": run.device,
        "train_time_s": run.wall_time_s(),
        "created_at": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    }
    cpu = lambda sd: {k: v.detach().cpu().clone() for k, v in sd.items()}  # noqa: E731
    save_checkpoint(run.out_path, {
        "config": run.config.to_dict(),
        "model": cpu(_ema_state_dict(run.policy, run.ema)),
        "training_state": {"model": cpu(run.policy.state_dict()), "optimizer": run.optimizer.state_dict(),
                           "lr_scheduler": run.scheduler.state_dict(), "ema": run.ema.state_dict(),
                           "generator": run.generator.get_state(), "step": step},
        "loss_history": run.history,
        "provenance": provenance,
    })
