"""``power --simulate``: simulated participants first, then the power analysis on them, labelled
a model-based estimate. Runs the simulator (a few short trials)."""

from __future__ import annotations

import json
import socket
import tempfile

import pytest

from tests.analysis.conftest import run_cli

pytest.importorskip("pybullet")

PROTOCOL = """\
study: tiny_power
methods:
  - controller: cartesian
  - controller: hitl_oracle
tasks:
  - task: shape_match
trials_per_block: 1
familiarization_s: 0
trial_timeout_s: 8
counterbalancing:
  scheme: balanced-latin-square
"""


def test_simulate_then_power_is_a_model_based_estimate(tmp_path):
    protocol = tmp_path / "tiny.yaml"
    protocol.write_text(PROTOCOL, encoding="utf-8")
    out = tmp_path / "power"
    assert run_cli("power", "--simulate", protocol, "--participants", "3", "--data",
                   tmp_path / "study", "--n", "4", "--sims", "50", "--out", out) == 0
    document = json.loads((out / "power.json").read_text(encoding="utf-8"))
    assert document["label"].startswith("model-based estimate")
    assert document["design"]["n_pilot"] == 3
    # the focal method is the shared-control one, found from its controller
    assert document["design"]["focal"] == "hitl_oracle"
    assert document["design"]["methods"] == ["cartesian", "hitl_oracle"]
    assert {r["measure"] for r in document["power"]} >= {"completion_time", "success"}
    assert "model-based estimate" in (out / "power.html").read_text(encoding="utf-8")
    assert (tmp_path / "study" / "export" / "trials.csv").is_file()


def test_without_data_the_simulated_pilot_is_kept_in_a_scratch_directory_removed_after(
        tmp_path, monkeypatch):
    protocol = tmp_path / "tiny.yaml"
    protocol.write_text(PROTOCOL, encoding="utf-8")
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    out = tmp_path / "power"
    assert run_cli("power", "--simulate", protocol, "--participants", "2", "--n", "4",
                   "--sims", "20", "--out", out) == 0
    assert json.loads((out / "power.json").read_text(encoding="utf-8"))["design"]["n_pilot"] == 2
    assert not list(scratch.glob("hitl-power-*"))  # the scene's URDF file may stay


def test_simulate_needs_participants(tmp_path, capsys):
    protocol = tmp_path / "tiny.yaml"
    protocol.write_text(PROTOCOL, encoding="utf-8")
    assert run_cli("power", "--simulate", protocol, "--out", tmp_path / "o") == 2
    assert capsys.readouterr().err.strip() == "error: --simulate needs --participants N"


def _free_address() -> str:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return f"127.0.0.1:{probe.getsockname()[1]}"


@pytest.mark.parametrize("bad, says", [
    (("--out", "{tmp}/a_file"), "exists and is not a directory"),
    (("--out", "{tmp}/out", "--spec", "{tmp}/no_spec.yaml"), "no_spec.yaml"),
    (("--out", "{tmp}/out", "--backend", "ray", "--address", "{free}"), "nothing answers there"),
])
def test_what_the_power_run_cannot_use_is_refused_before_the_pilot_is_simulated(
        tmp_path, capsys, bad, says):
    protocol = tmp_path / "tiny.yaml"
    protocol.write_text(PROTOCOL, encoding="utf-8")
    (tmp_path / "a_file").write_text("not a directory")
    args = [a.format(tmp=tmp_path, free=_free_address()) for a in bad]
    assert run_cli("power", "--simulate", protocol, "--participants", "2", "--data",
                   tmp_path / "study", "--n", "4", "--sims", "20", *args) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and says in lines[0], lines
    assert not (tmp_path / "study").exists()  # nothing simulated, nothing written

