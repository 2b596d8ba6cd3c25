"""Policy checkpoints: config, normaliser, EMA weights, training state and provenance in one file.

A checkpoint is a ``torch.save`` dict of plain types and tensors, loaded with
``weights_only=True`` (no pickled code runs on load)::

    format, format_version
    config            the policy config as a dict (``PolicyConfig.to_dict``)
    model             state_dict with the EMA weights (what predicts), normalisers included
    training_state    raw weights, optimizer, lr scheduler, EMA, step, RNG states (for --resume)
    loss_history      [[step, loss, lr], ...]
    provenance        demos path and SHA-256, demos provenance, versions, seed, train time, created_at
"""

from __future__ import annotations

import os
from pathlib import Path

import torch

from hitl_study.errors import UserInputError, echo
from hitl_study.policy.modeling import DiffusionPolicy
from hitl_study.policy.presets import config_from_dict

FORMAT_NAME = "hitl_study.policy_checkpoint"
FORMAT_VERSION = 1


def save_checkpoint(path: str | Path, payload: dict) -> Path:
    """Write ``payload`` (the keys above) atomically: a crash never leaves a half-written file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    torch.save({"format": FORMAT_NAME, "format_version": FORMAT_VERSION, **payload}, tmp)
    os.replace(tmp, path)
    return path


def load_checkpoint(path: str | Path) -> dict:
    """Read a checkpoint dict; ``UserInputError`` if missing, unreadable or not a policy checkpoint.

    Checked here: the format name, an integer ``format_version`` this code reads (1 ..
    :data:`FORMAT_VERSION`), and a ``config`` (a valid policy config) and ``model`` (a state dict).
    """
    path = Path(path)
    if not path.is_file():
        raise UserInputError("no such checkpoint file" if not path.is_dir() else
                             "is a directory, expected a checkpoint file", path=path)
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many kinds for a corrupt or foreign file
        raise UserInputError(f"cannot read as a checkpoint ({type(exc).__name__})", path=path) from None
    if not isinstance(data, dict) or data.get("format") != FORMAT_NAME:
        raise UserInputError("not a hitl_study policy checkpoint", path=path)
    version = data.get("format_version")
    if isinstance(version, bool) or not isinstance(version, int) or not 1 <= version <= FORMAT_VERSION:
        raise UserInputError(f"checkpoint format_version {echo(version)}: this version of hitl_study "
                             f"reads 1 to {FORMAT_VERSION}", path=path, key="format_version")
    if not isinstance(data.get("config"), dict) or not isinstance(data.get("model"), dict):
        raise UserInputError("checkpoint lacks its policy config or model weights", path=path)
    try:
        config_from_dict(data["config"])
    except UserInputError as exc:
        raise UserInputError(f"checkpoint config: {exc.message}", path=path,
                             key=None if exc.key is None else f"config.{exc.key}") from None
    return data


def policy_from_checkpoint(data: dict) -> DiffusionPolicy:
    """Build the policy of a loaded checkpoint dict, EMA weights in, in eval mode."""
    policy = DiffusionPolicy(config_from_dict(data["config"]))
    policy.load_state_dict(data["model"])
    return policy.eval()


def load_policy(path: str | Path) -> DiffusionPolicy:
    """The trained policy stored at ``path``, ready for ``predict``.

    Parameters
    ----------
    path : str or Path
        A checkpoint written by :func:`hitl_study.policy.training.train`.

    Returns
    -------
    DiffusionPolicy
        In eval mode; ``policy.config`` is the checkpoint's config.
    """
    data = load_checkpoint(path)
    try:
        return policy_from_checkpoint(data)
    except (RuntimeError, KeyError, ValueError, TypeError) as exc:  # weights that do not fit
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise UserInputError(f"checkpoint weights do not fit its config ({first})", path=path) from None
