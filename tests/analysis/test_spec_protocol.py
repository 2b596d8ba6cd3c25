"""``analyze --protocol``: methods, tasks, focal method and baselines from the protocol."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pytest

from hitl_study.analysis.spec import AnalysisSpec
from hitl_study.analysis.spec_protocol import spec_from_protocol
from hitl_study.errors import UserInputError
from hitl_study.registry import CONTROLLERS
from tests.analysis.conftest import read_results, run_cli

REPO = Path(__file__).resolve().parents[2]
STUDY = REPO / "protocols" / "hitl_d_user_study.yaml"


def _protocol(tmp_path: Path, methods: str, extra: str = "") -> Path:
    path = tmp_path / "protocol.yaml"
    path.write_text(f"study: pilot\nmethods: {methods}\ntasks: [{{task: unstack, label: Unstack}}, "
                    f"{{task: screwdriver}}]\n{extra}", encoding="utf-8")
    return path


def test_the_study_protocol_gives_the_thesis_analysis():
    spec = spec_from_protocol(STUDY)
    default = AnalysisSpec()
    assert spec.title == "hitl_d_user_study"
    assert (spec.methods, spec.tasks, spec.focal) == (default.methods, default.tasks, default.focal)
    assert spec.baselines == default.baselines  # Point-and-Go bold, Cartesian underline
    assert spec.metrics == default.metrics


def test_focal_is_the_first_shared_control_method_by_its_controller_not_its_name(tmp_path):
    @dataclass
    class Assist:  # a plugin controller that declares assistance; its name says nothing
        config_class = object
        has_assistance = True

    CONTROLLERS.add("zz_helper", Assist)
    try:
        path = _protocol(tmp_path, "[{controller: cartesian}, {controller: point_and_go}, "
                         "{controller: zz_helper, name: helper, label: Helper}, "
                         "{controller: hitl_d}]")
        spec = spec_from_protocol(path)
    finally:
        CONTROLLERS.remove("zz_helper")
    assert spec.focal == "helper"
    assert [(b.method, b.mark) for b in spec.baselines] == [
        ("point_and_go", "bold"), ("cartesian", "underline"), ("hitl_d", "italic")]
    assert [(t.id, t.label) for t in spec.tasks] == [
        ("unstack", "Unstack"), ("screwdriver", "screwdriver"), ("all", "All tasks")]


def test_protocol_focal_key_wins_and_is_validated(tmp_path):
    path = _protocol(tmp_path, "[{controller: cartesian}, {controller: point_and_go}, "
                     "{controller: hitl_d}]", "focal: point_and_go\n")
    spec = spec_from_protocol(path)
    assert spec.focal == "point_and_go"
    assert [b.method for b in spec.baselines] == ["cartesian", "hitl_d"]
    bad = _protocol(tmp_path, "[{controller: cartesian}, {controller: hitl_d}]", "focal: hitl_x\n")
    with pytest.raises(UserInputError) as error:
        spec_from_protocol(bad)
    assert error.value.line == 4 and error.value.key == "focal"
    assert "focal 'hitl_x' is not a method of this protocol" in error.value.message


def test_no_shared_control_method_needs_a_focal(tmp_path):
    path = _protocol(tmp_path, "[{controller: cartesian}, {controller: point_and_go}]")
    with pytest.raises(UserInputError, match="no shared-control method"):
        spec_from_protocol(path)


def test_spec_keys_override_the_protocol(tmp_path):
    spec_path = tmp_path / "spec.yaml"
    spec_path.write_text("focal: point_and_go\nalpha: 0.01\n", encoding="utf-8")
    spec = spec_from_protocol(STUDY, spec_path)
    assert spec.focal == "point_and_go" and spec.alpha == 0.01
    # baselines are derived from the spec's focal: the nearest method before it first
    assert [(b.method, b.mark) for b in spec.baselines] == [("cartesian", "bold"),
                                                           ("hitl_d", "underline")]


def test_spec_naming_a_method_the_protocol_lacks(tmp_path):
    spec_path = tmp_path / "spec.yaml"
    spec_path.write_text("alpha: 0.05\nbaselines:\n  - {method: cartesian, mark: bold}\n"
                         "  - {method: joystick, mark: underline}\n", encoding="utf-8")
    with pytest.raises(UserInputError) as error:
        spec_from_protocol(STUDY, spec_path)
    assert error.value.one_line().startswith(
        f"{spec_path}:4: baselines.1.method: 'joystick' is not in the protocol "
        "hitl_d_user_study.yaml")


def test_analyze_with_protocol(example_export, tmp_path):
    out = tmp_path / "out"
    assert run_cli("analyze", "--data", example_export, "--protocol", STUDY, "--out", out,
                   "--include-synthetic") == 0
    results = read_results(out)
    assert results["title"] == "hitl_d_user_study" and results["focal"] == "hitl_d"
    assert results["baselines"] == ["point_and_go", "cartesian"]
    # the example export records a made-up protocol hash: the analysis says it differs
    assert any(n.startswith("the protocol hitl_d_user_study.yaml is not the file the sessions "
                            "ran with") for n in results["notes"])


def test_data_with_a_method_the_protocol_lacks(example_export, tmp_path, capsys):
    path = _protocol(tmp_path, "[{controller: cartesian}, {controller: hitl_d}]")
    assert run_cli("analyze", "--data", example_export, "--protocol", path, "--out",
                   tmp_path / "o", "--include-synthetic") == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert err == (f"error: {example_export / 'trials.csv'}: method point_and_go is not in the "
                   "protocol protocol.yaml (cartesian, hitl_d)")


def test_spec_focal_not_in_protocol_names_its_line(tmp_path):
    spec_path = tmp_path / "spec.yaml"
    spec_path.write_text("alpha: 0.05\nfocal: teleporter\n", encoding="utf-8")
    with pytest.raises(UserInputError) as error:
        spec_from_protocol(STUDY, spec_path)
    assert error.value.one_line() == (
        f"{spec_path}:2: focal: 'teleporter' is not in the protocol hitl_d_user_study.yaml "
        "(expected one of cartesian, point_and_go, hitl_d)")


def test_no_note_when_the_export_ran_this_protocol(example_export, tmp_path):
    import hashlib
    import json
    import shutil

    export = tmp_path / "export"
    shutil.copytree(example_export, export)
    digest = hashlib.sha256(STUDY.read_bytes()).hexdigest()
    (export / "provenance.json").write_text(json.dumps({"protocol_hash": f"abc,{digest}"}),
                                            encoding="utf-8")
    out = tmp_path / "out"
    assert run_cli("analyze", "--data", export, "--protocol", STUDY, "--out", out,
                   "--include-synthetic") == 0
    assert not any("is not the file the sessions ran with" in n
                   for n in read_results(out)["notes"])
