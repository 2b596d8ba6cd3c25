"""Malformed protocols exit 2 with one line naming the file, the line and the key."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from hitl_study.errors import UserInputError
from hitl_study.study.protocol import load_protocol

from .conftest import PROTOCOL


def test_valid_protocol_loads_with_defaults(protocol_file):
    loaded = load_protocol(protocol_file)
    p = loaded.protocol
    assert [m.id for m in p.methods] == ["core_alpha", "core_beta", "core_gamma"]
    assert p.block_order == "method-major"
    assert p.counterbalancing.scheme == "balanced-latin-square"
    assert p.trial_seed("core_reach", 2) == 1
    assert len(loaded.sha256) == 64


CASES = {
    "unknown key": (PROTOCOL.replace("trials_per_block: 2", "trials_per_blok: 2"), 9,
                    "trials_per_blok", "unknown key"),
    "wrong type": (PROTOCOL.replace("trials_per_block: 2", "trials_per_block: many"), 9,
                   "trials_per_block", "integer"),
    "missing field": (PROTOCOL.replace("study: core_test\n", ""), 1, "study", "missing"),
    "unknown controller": (PROTOCOL.replace("controller: core_beta", "controller: warp_drive"), 4,
                           "methods.1.controller", "unknown controller 'warp_drive'"),
    "unknown task": (PROTOCOL.replace("task: core_place", "task: juggling"), 8,
                     "tasks.1.task", "unknown task 'juggling'"),
    "bad block order": (PROTOCOL + "block_order: random-major\n", 15, "block_order", "method-major"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_malformed_protocol_names_file_line_key(tmp_path, case):
    text, line, key, words = CASES[case]
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(UserInputError) as info:
        load_protocol(path)
    message = info.value.one_line()
    assert message.startswith(f"{path}:{line}: {key}: "), message
    assert words in message
    assert "\n" not in message


def test_unknown_form_is_refused(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(PROTOCOL.replace("after_method: [sus]", "after_method: [suss]"))
    with pytest.raises(UserInputError, match=r"bad.yaml:14: forms.after_method.0: unknown form 'suss'"):
        load_protocol(path)


@pytest.mark.parametrize(
    "content, expected",
    [("", "file is empty"), ("study: [unclosed", "not valid YAML"), ("- a\n- b\n", "mapping")],
)
def test_empty_and_non_yaml_files(tmp_path, content, expected):
    path = tmp_path / "p.yaml"
    path.write_text(content)
    with pytest.raises(UserInputError, match=expected):
        load_protocol(path)


def _cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hitl_study", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=120)


def test_cli_validate_errors_exit_2_without_traceback(tmp_path):
    missing = _cli("protocol", "validate", str(tmp_path / "nope.yaml"))
    assert missing.returncode == 2
    assert missing.stderr.strip() == f"error: {tmp_path / 'nope.yaml'}: no such file"
    bad = tmp_path / "bad.yaml"
    bad.write_text(textwrap.dedent("""\
        study: s
        methods:
          - controller: no_such_controller
        tasks:
          - task: no_such_task
        """))
    result = _cli("protocol", "validate", str(bad))
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith(f"error: {bad}:3: methods.0.controller: unknown controller")
