"""Malformed ``run`` and ``survey`` arguments: one line, exit status 2, nothing written."""

from __future__ import annotations

import pytest

from tests.corpus.harness import assert_refused
from tests.study.conftest import PROTOCOL

SUS_ANSWERS = "1\n2\n3\n4\n5\n1\n2\n3\n4\n5\ny\n"


@pytest.fixture
def protocol(tmp_path):
    path = tmp_path / "protocol.yaml"
    path.write_text(PROTOCOL)
    return path


@pytest.mark.parametrize("extra, mentions", [
    ([], ("Missing option '--input'", "keyboard, gamepad, standin")),
    (["--input", "joystick"], ("--input 'joystick'", "keyboard, gamepad, standin")),
    (["--input", ""], ("--input ''",)),
    (["--input", "STANDIN"], ("--input 'STANDIN'",)),
    (["--input", "keyboard"], ("add --gui",)),
    (["--input", "standin", "--tick-sleep-s", "x"], ("Invalid value for '--tick-sleep-s'",)),
    (["--input", "standin", "--input"], ("'--input' requires an argument",)),
])
def test_run_without_a_proper_input_writes_no_session(extra, mentions, protocol, tmp_path, capsys):
    data = tmp_path / "data"
    assert_refused(["run", protocol, "--participant", "P01", "--data", data, *extra], capsys,
                   mentions=mentions)
    assert not data.exists()


@pytest.mark.parametrize("where", ["file", "under-a-file"])
def test_run_with_a_data_directory_that_is_a_file(where, protocol, tmp_path, capsys):
    (tmp_path / "f").write_text("x")
    data = tmp_path / "f" if where == "file" else tmp_path / "f" / "data"
    assert_refused(["run", protocol, "--participant", "P01", "--data", data, "--input", "standin"],
                   capsys, mentions=("is a file",))
    assert (tmp_path / "f").read_text() == "x"


@pytest.mark.parametrize("args, mentions", [
    (["--out", "{tmp}/a.txt"], (".json or .csv",)),
    (["--out", "{tmp}/a"], (".json or .csv",)),
    (["--out", "{tmp}/a.json.gz"], (".json or .csv",)),
    (["--out", "{tmp}/dir.json"], ("is a directory",)),
    (["--out", "{tmp}/f/a.json"], ("is a file, so it cannot hold",)),
    (["--out", "{tmp}/a.json", "--option", "weighted"], ("NAME=true or NAME=false",)),
    (["--out", "{tmp}/a.json", "--option", "weighted=yes"], ("NAME=true or NAME=false",)),
    (["--out", "{tmp}/a.json", "--seed", "x"], ("Invalid value for '--seed'",)),
])
def test_survey_with_bad_arguments_writes_nothing(args, mentions, tmp_path, capsys):
    (tmp_path / "dir.json").mkdir()
    (tmp_path / "f").write_text("x")
    before = sorted(p.name for p in tmp_path.iterdir())
    argv = ["survey", "sus", *[a.format(tmp=tmp_path) for a in args]]
    assert_refused(argv, capsys, mentions=mentions, stdin=SUS_ANSWERS)
    assert sorted(p.name for p in tmp_path.iterdir()) == before


@pytest.mark.parametrize("stored, mentions", [
    ("not json", ("cannot read answers file",)),
    ("[]", ("not a hitl-study answers file",)),
    ('{"format": 99}', ("not a hitl-study answers file",)),
])
def test_survey_resuming_a_file_that_is_not_an_answers_file(stored, mentions, tmp_path, capsys):
    for name in ("a.json", "b.csv.partial.json"):
        (tmp_path / name).write_text(stored)
    assert_refused(["survey", "sus", "--out", tmp_path / "a.json"], capsys, mentions=mentions,
                   stdin=SUS_ANSWERS)
    assert_refused(["survey", "sus", "--out", tmp_path / "b.csv"], capsys, mentions=mentions,
                   stdin=SUS_ANSWERS)
    assert (tmp_path / "a.json").read_text() == stored
    assert not (tmp_path / "b.csv").exists()


def test_survey_of_a_form_that_does_not_exist(tmp_path, capsys):
    assert_refused(["survey", "no_such_form", "--out", tmp_path / "a.json"], capsys,
                   stdin=SUS_ANSWERS)
    assert list(tmp_path.iterdir()) == []
