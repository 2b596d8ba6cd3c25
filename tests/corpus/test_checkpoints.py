"""Bad checkpoints of a protocol's policy methods: refused by ``protocol validate`` (and ``run``,
``simulate``) as one line, exit 2, before a session exists; and by ``train --resume``."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import torch

from hitl_study.policy.checkpoint import FORMAT_VERSION, save_checkpoint
from hitl_study.policy.modeling import DiffusionPolicy
from hitl_study.policy.presets import resolve_config
from tests.corpus.harness import assert_refused, run_cli


def protocol_text(params: str, controller: str = "hitl_d") -> str:
    return f"""\
study: corpus_checkpoints
methods:
  - controller: cartesian
  - controller: {controller}
    params: {params}
tasks: [{{task: unstack}}, {{task: screwdriver}}]
trials_per_block: 1
"""


@pytest.fixture(scope="module")
def policies(tmp_path_factory) -> Path:
    """A real (untrained) hitl_d and hitl_hgd checkpoint, and the config dicts they hold."""
    folder = tmp_path_factory.mktemp("policies")
    for method in ("hitl_d", "hitl_hgd"):
        config = resolve_config(method)
        if method == "hitl_hgd":  # filled in from the demonstrations when trained
            config = dataclasses.replace(config, task_objects=("cube",))
        model = DiffusionPolicy(config).state_dict()
        save_checkpoint(folder / f"{method}.pt", {"config": config.to_dict(), "model": model})
    return folder


def _payload(policies: Path, method: str = "hitl_d") -> dict:
    return torch.load(policies / f"{method}.pt", weights_only=True)


def _bad_files(policies: Path) -> dict:
    good = _payload(policies)
    wrong_config = {**good, "config": {**good["config"], "fps_input_max": "many"}}
    return {
        "empty file": b"",
        "text file": b"not a checkpoint at all\n",
        "random bytes": bytes(range(256)) * 64,
        "a zip that is no torch file": b"PK\x05\x06" + b"\x00" * 18,
        "a list": [1, 2, 3],
        "no format": {"config": good["config"], "model": good["model"]},
        "foreign format": {**good, "format": "someone.else"},
        "format_version 99": {**good, "format_version": FORMAT_VERSION + 98},
        "format_version 0": {**good, "format_version": 0},
        "format_version a string": {**good, "format_version": "1"},
        "format_version a float": {**good, "format_version": 1.5},
        "format_version missing": {k: v for k, v in good.items() if k != "format_version"},
        "config missing": {k: v for k, v in good.items() if k != "config"},
        "model missing": {k: v for k, v in good.items() if k != "model"},
        "config of an unknown method": {**good, "config": {**good["config"], "method": "hitl_x"}},
        "config with a bad value": wrong_config,
        "weights that do not fit": {**good, "model": {"encoder.weight": torch.zeros(2)}},
        "a hitl_hgd policy for hitl_d": _payload(policies, "hitl_hgd"),
    }


CASES = ["empty file", "text file", "random bytes", "a zip that is no torch file", "a list",
         "no format", "foreign format", "format_version 99", "format_version 0",
         "format_version a string", "format_version a float", "format_version missing",
         "config missing", "model missing", "config of an unknown method", "config with a bad value",
         "weights that do not fit", "a hitl_hgd policy for hitl_d"]
MENTIONS = {
    "format_version 99": "format_version", "format_version 0": "format_version",
    "format_version a string": "format_version", "format_version missing": "format_version",
    "format_version a float": "format_version", "a hitl_hgd policy for hitl_d": "a hitl_hgd policy",
    "weights that do not fit": "do not fit", "foreign format": "not a hitl_study policy checkpoint",
    "no format": "not a hitl_study policy checkpoint",
}


def _write(path: Path, content) -> None:
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        torch.save(content, path)


@pytest.mark.parametrize("case", CASES)
def test_protocol_validate_refuses_a_bad_checkpoint(case, policies, tmp_path, capsys):
    checkpoint = tmp_path / "policy.pt"
    _write(checkpoint, _bad_files(policies)[case])
    protocol = tmp_path / "protocol.yaml"
    protocol.write_text(protocol_text(f"{{checkpoint: {checkpoint}}}"))
    mentions = (f"{protocol}:5: methods.1.params.checkpoint", str(checkpoint), MENTIONS.get(case, ""))
    assert_refused(["protocol", "validate", protocol], capsys, mentions=mentions)
    data = tmp_path / "data"
    assert_refused(["run", protocol, "--participant", "P01", "--data", data, "--input", "standin"],
                   capsys, mentions=mentions)
    assert_refused(["simulate", protocol, "--participants", "1", "--data", data], capsys,
                   mentions=mentions)
    assert not data.exists()


@pytest.mark.parametrize("params, mentions", [
    ("{checkpoint: /nowhere/policy.pt}", ("no hitl_d policy for task 'unstack'", "/nowhere/policy.pt")),
    ("{policy_dir: /nowhere}", ("methods.1.params.policy_dir", "hitl_d_unstack.pt", "train-all")),
    ("{checkpoint: '', policy_dir: /nowhere}", ("no hitl_d policy",)),
])
def test_missing_checkpoints_are_named(params, mentions, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the default policy_dir is looked up from here
    protocol = tmp_path / "protocol.yaml"
    protocol.write_text(protocol_text(params))
    assert_refused(["protocol", "validate", protocol], capsys, mentions=mentions)


def test_a_directory_named_as_checkpoint(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    folder = tmp_path / "policy.pt"
    folder.mkdir()
    protocol = tmp_path / "protocol.yaml"
    protocol.write_text(protocol_text(f"{{checkpoint: {folder}}}"))
    assert_refused(["protocol", "validate", protocol], capsys, mentions=("no hitl_d policy",))


def test_one_missing_task_policy_in_a_policy_dir(policies, tmp_path, capsys):
    folder = tmp_path / "policies"
    folder.mkdir()
    (folder / "hitl_d_unstack.pt").write_bytes((policies / "hitl_d.pt").read_bytes())
    protocol = tmp_path / "protocol.yaml"
    protocol.write_text(protocol_text(f"{{policy_dir: {folder}}}"))
    assert_refused(["protocol", "validate", protocol], capsys,
                   mentions=("no hitl_d policy for task 'screwdriver'",))


def test_good_checkpoints_pass_and_can_be_skipped(policies, tmp_path, capsys):
    protocol = tmp_path / "protocol.yaml"
    protocol.write_text(protocol_text(f"{{checkpoint: {policies / 'hitl_hgd.pt'}}}", "hitl_hgd"))
    outcome = run_cli(["protocol", "validate", protocol], capsys)
    assert outcome.code == 0, outcome.err
    protocol.write_text(protocol_text("{policy_dir: /nowhere}"))
    assert run_cli(["protocol", "validate", "--skip-checkpoints", protocol], capsys).code == 0


@pytest.fixture(scope="module")
def demos(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("demos") / "d.zarr"
    from hitl_study.policy.synthetic import make_synthetic_demonstrations

    make_synthetic_demonstrations(out, n_episodes=2, steps_per_episode=5, points_per_step=50, seed=0)
    return out


@pytest.mark.parametrize("case", ["text file", "format_version 99", "format_version a string",
                                  "no format", "training state missing"])
def test_train_resume_refuses_a_bad_checkpoint(case, policies, demos, tmp_path, capsys):
    out = tmp_path / "policy.pt"
    bad = _bad_files(policies)
    _write(out, _payload(policies) if case == "training state missing" else bad[case])
    assert_refused(["train", "hitl_d", "--demos", demos, "--out", out, "--resume", "--steps", "2"],
                   capsys, mentions=(str(out),))

