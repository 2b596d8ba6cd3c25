"""``hitl-study analyze`` errors: one line on stderr, exit status 2, no traceback."""

from __future__ import annotations

import subprocess
import sys

import pandas as pd
import pytest

from hitl_study import constants as C
from tests.analysis.conftest import run_cli


def _error_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err
    assert len(err.splitlines()) == 1, err
    return err


def test_missing_file(tmp_path, capsys):
    assert run_cli("analyze", "--trials", tmp_path / "nope.csv", "--out", tmp_path / "o") == 2
    assert _error_line(capsys) == f"error: {tmp_path / 'nope.csv'}: no such file"


def test_missing_required_columns(example_export, tmp_path, capsys):
    trials = pd.read_csv(example_export / "trials.csv").drop(columns=[C.TASK])
    trials.to_csv(tmp_path / "trials.csv", index=False)
    assert run_cli("analyze", "--trials", tmp_path / "trials.csv", "--out", tmp_path / "o") == 2
    line = _error_line(capsys)
    assert "missing required column(s) task" in line and "trials.csv" in line


def test_non_numeric_metric_names_line(example_export, tmp_path, capsys):
    trials = pd.read_csv(example_export / "trials.csv")
    trials[C.COMPLETION_TIME_S] = trials[C.COMPLETION_TIME_S].astype(object)
    trials.loc[4, C.COMPLETION_TIME_S] = "fast"
    trials.to_csv(tmp_path / "trials.csv", index=False)
    assert run_cli("analyze", "--trials", tmp_path / "trials.csv", "--out", tmp_path / "o") == 2
    assert ("trials.csv:6: completion_time_s: value 'fast', expected a finite number of "
            "seconds >= 0") in _error_line(capsys)


def test_bad_spec_yaml(example_export, tmp_path, capsys):
    (tmp_path / "spec.yaml").write_text("alpha: 0.05\nfocul: hitl_d\n", encoding="utf-8")
    assert run_cli("analyze", "--data", example_export, "--spec", tmp_path / "spec.yaml",
                   "--out", tmp_path / "o") == 2
    assert _error_line(capsys) == f"error: {tmp_path / 'spec.yaml'}:2: focul: unknown key"


def test_focal_not_in_data(example_export, tmp_path, capsys):
    (tmp_path / "spec.yaml").write_text("focal: teleporter\n", encoding="utf-8")
    assert run_cli("analyze", "--data", example_export, "--spec", tmp_path / "spec.yaml",
                   "--out", tmp_path / "o", "--include-synthetic") == 2
    assert "focal: method(s) teleporter not in the trials" in _error_line(capsys)


def test_likert_out_of_range(example_export, tmp_path, capsys):
    scores = pd.read_csv(example_export / "scores.csv")
    scores.loc[scores[C.FORM] == "likert_teleop", C.SCORE] = 9
    scores.to_csv(tmp_path / "scores.csv", index=False)
    assert run_cli("analyze", "--trials", example_export / "trials.csv", "--scores",
                   tmp_path / "scores.csv", "--out", tmp_path / "o") == 2
    line = _error_line(capsys)
    assert f"{tmp_path / 'scores.csv'}:" in line and "score: value 9, expected 1..7" in line


@pytest.mark.parametrize("args", [[], ["--data", "D", "--trials", "T"]])
def test_data_xor_trials(tmp_path, capsys, args):
    assert run_cli("analyze", *args, "--out", tmp_path / "o") == 2
    assert "give either a data directory (--data) or a trials file (--trials)" in _error_line(capsys)


def test_subprocess_console_script(tmp_path):
    """The installed entry point: one line, exit 2, no traceback."""
    proc = subprocess.run([sys.executable, "-m", "hitl_study", "analyze", "--data",
                           str(tmp_path / "missing"), "--out", str(tmp_path / "o")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip() == f"error: {tmp_path / 'missing'}: no such directory"
