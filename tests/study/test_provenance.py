"""Session provenance: every method's resolved config and checkpoint, exported, with no absolute paths."""

from __future__ import annotations

import hashlib
import json

import pandas as pd

from hitl_study.cli import main
from hitl_study.policy.checkpoint import save_checkpoint
from hitl_study.policy.presets import make_config
from hitl_study.study.protocol import load_protocol
from hitl_study.study.runner import run_session
from hitl_study.study.standin import StandInApparatus, StandInRespondent
from hitl_study.study.store import Store
from hitl_study.workflows.checkpoints import PolicyCheckpoints

TRAINING = {"demos_path": "/root/demos/hitl_d_core_reach.zarr", "demos_sha256": "d" * 64,
            "steps": 1200, "seed": 7, "episodes": 40}


def _policy_study(tmp_path, protocol_file):
    data = tmp_path / "data"
    checkpoint = save_checkpoint(data / "policies" / "hitl_d_core_reach.pt",
                                 {"config": make_config("hitl_d", "fast").to_dict(), "model": {},
                                  "provenance": TRAINING})
    text = protocol_file.read_text().replace(
        "  - controller: core_gamma\n",
        f"  - controller: hitl_d\n    params: {{policy_dir: {data / 'policies'}, policy_hz: 5}}\n")
    protocol_file.write_text(text)
    with Store(data) as store:
        run_session(load_protocol(protocol_file), store, "P01",
                    StandInApparatus(checkpoints=PolicyCheckpoints()),
                    StandInRespondent(), synthetic=True)
    return data, checkpoint


def test_a_session_records_resolved_configs_and_the_checkpoint_it_loads(protocol_file, tmp_path):
    data, checkpoint = _policy_study(tmp_path, protocol_file)
    with Store(data) as store:
        methods = {m["method"]: m for m in store.session_for("P01").provenance["methods"]}
    assert set(methods) == {"core_alpha", "core_beta", "hitl_d"}
    assert methods["core_alpha"]["params"]["linear_cap"] == [0.05, 0.05, 0.08]
    assert methods["core_alpha"]["checkpoints"] == {}
    policy = methods["hitl_d"]
    assert policy["params"]["policy_hz"] == 5.0 and policy["params"]["threads"] == 1
    assert policy["params"]["policy_dir"] == "policies"  # relative to the data directory
    reach = policy["checkpoints"]["core_reach"]
    assert reach["path"] == "policies/hitl_d_core_reach.pt"
    assert reach["sha256"] == hashlib.sha256(checkpoint.read_bytes()).hexdigest()
    assert reach["training"] == {**TRAINING, "demos_path": "hitl_d_core_reach.zarr"}
    place = policy["checkpoints"]["core_place"]
    assert place["path"] is None and "hitl_d_core_place.pt" in place["missing"]


def test_export_writes_methods_csv_and_no_output_holds_an_absolute_path(
        protocol_file, tmp_path, capsys):
    data, checkpoint = _policy_study(tmp_path, protocol_file)
    out = tmp_path / "export"
    assert main(["export", "--data", str(data), "--out", str(out)]) == 0
    methods = pd.read_csv(out / "methods.csv")
    assert len(methods) == 1 + 1 + 2  # core_alpha, core_beta, hitl_d x 2 tasks
    row = methods[(methods.method == "hitl_d") & (methods.task == "core_reach")].iloc[0]
    assert row.checkpoint == "policies/hitl_d_core_reach.pt"
    assert row.checkpoint_sha256 == hashlib.sha256(checkpoint.read_bytes()).hexdigest()
    assert (row.training_steps, row.training_seed) == (1200, 7)
    assert json.loads(row.params)["policy_hz"] == 5.0
    alpha = methods[methods.method == "core_alpha"].iloc[0]
    assert alpha.controller == "core_alpha" and pd.isna(alpha.checkpoint)
    assert main(["export", "--data", str(data), "--out", str(tmp_path / "pq"),
                 "--format", "parquet"]) == 0
    for directory in (out, tmp_path / "pq"):
        for path in directory.iterdir():
            text = path.read_bytes()
            for prefix in (str(tmp_path), "/home/", "/root/", "/work/", "/tmp/"):
                assert prefix.encode() not in text, (path.name, prefix)
    provenance = json.loads((out / "provenance.json").read_text())
    assert provenance["protocol_paths"] == ["protocol.yaml"]


def test_a_session_recorded_before_methods_were_exports_its_method_names(tmp_path, capsys):
    data = tmp_path / "data"
    with Store(data) as store:
        store.set_meta("study", "old_study")
        store.register_session(
            "P01", "old_study", seed=1, synthetic=False,
            assign=lambda slot: (["core_beta", "core_alpha"], 0,
                                 {"protocol_path": "/home/someone/old.yaml"}))
    assert main(["export", "--data", str(data), "--out", str(tmp_path / "out")]) == 0
    methods = pd.read_csv(tmp_path / "out" / "methods.csv")
    assert list(methods.method) == ["core_beta", "core_alpha"]
    assert methods.controller.isna().all() and methods.task.isna().all()
    provenance = json.loads((tmp_path / "out" / "provenance.json").read_text())
    assert provenance["sessions"]["P01"]["protocol_path"] == "old.yaml"
    assert provenance["protocol_paths"] == ["old.yaml"]
