"""Shared fixtures: one tiny synthetic demonstration and tiny seeded policy configs."""

from __future__ import annotations

import pytest
import torch

from hitl_study.policy.presets import make_config
from hitl_study.policy.synthetic import make_synthetic_demonstrations

# One thread: on 2 shared cores, two threads of a tiny model are slower (they wait for each other).
torch.set_num_threads(1)


def tiny_config(method: str, training: dict | None = None, **overrides):
    """A seeded config small enough to train in seconds (same structure as the presets).

    The label is the frame's own orientation (no lead) unless ``label_lead_s`` is given: the
    tests of reproduction compare against the demonstrated orientations themselves."""
    return make_config(
        method, "fast", **{"n_points": 128, "state_hidden_dim": 32, "label_lead_s": 0.0, **overrides},
        encoder=dict(hidden_dims=(16, 32), out_dim=32),
        unet=dict(down_dims=(32, 64), step_embed_dim=32),
        training={"batch_size": 32, "lr": 3e-3, "warmup_steps": 10, "subsample_steps": 64,
                  "checkpoint_every": 1000, **(training or {})},
    )


@pytest.fixture(scope="session")
def one_demo(tmp_path_factory):
    """A single 64-step synthetic demonstration (600 points per step)."""
    path = tmp_path_factory.mktemp("demos") / "one.zarr"
    return make_synthetic_demonstrations(path, n_episodes=1, steps_per_episode=64, points_per_step=600, seed=3)
