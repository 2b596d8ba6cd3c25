"""Checkpoints a controller names: found on disk, loaded once per file content, method checked."""

from __future__ import annotations

import pytest
import torch

from hitl_study.errors import UserInputError
from hitl_study.policy.checkpoint import save_checkpoint
from hitl_study.policy.modeling import DiffusionPolicy
from hitl_study.types import CheckpointRequest
from hitl_study.workflows.checkpoints import PolicyCheckpoints, load_checkpoint_policy
from tests.policy.conftest import tiny_config


def _save(path, method: str, seed: int):
    torch.manual_seed(seed)
    config = tiny_config(method)
    return save_checkpoint(path, {"config": config.to_dict(),
                                  "model": DiffusionPolicy(config).state_dict(),
                                  "provenance": {"steps": seed}})


def test_a_checkpoint_is_loaded_once_per_file_content(tmp_path):
    path = _save(tmp_path / "hitl_d_unstack.pt", "hitl_d", 1)
    request = CheckpointRequest("hitl_d", str(path), "checkpoint", "unstack")
    first = load_checkpoint_policy(request)
    assert load_checkpoint_policy(request) is first  # the next block, the next participant
    _save(path, "hitl_d", 2)  # retrained in place: other weights, loaded anew
    second = load_checkpoint_policy(request)
    assert second is not first
    weights = zip(first.state_dict().values(), second.state_dict().values())
    assert not all(torch.equal(a, b) for a, b in weights)
    assert PolicyCheckpoints().training(path) == {"steps": 2}


def test_a_missing_or_foreign_checkpoint_is_refused_naming_its_setting(tmp_path):
    missing = CheckpointRequest("hitl_hgd", str(tmp_path / "none.pt"), "policy_dir", "unstack")
    with pytest.raises(UserInputError) as info:
        PolicyCheckpoints().check(missing)
    assert info.value.key == "policy_dir" and str(tmp_path / "none.pt") in info.value.message
    assert "hitl-study train-all --methods hitl_hgd --tasks unstack" in info.value.message
    path = _save(tmp_path / "d.pt", "hitl_d", 1)
    with pytest.raises(UserInputError, match="a hitl_d policy; hitl_hgd needs a hitl_hgd one") as info:
        PolicyCheckpoints().check(CheckpointRequest("hitl_hgd", str(path), "checkpoint", "unstack"))
    assert info.value.key == "checkpoint"
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(UserInputError, match="cannot read as a checkpoint") as info:
        load_checkpoint_policy(CheckpointRequest("hitl_d", str(tmp_path / "junk.pt"), "checkpoint", "x"))
    assert info.value.key == "checkpoint"
