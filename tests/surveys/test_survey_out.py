"""``hitl-study survey --out``: the format follows the extension; closed or ended input writes nothing."""

from __future__ import annotations

import io
import json
import sys

import pandas as pd
import pytest

from tests.corpus.harness import assert_refused, run_cli

SUS_ANSWERS = "1\n2\n3\n4\n5\n1\n2\n3\n4\n5\ny\n"


def test_csv_out_writes_a_csv_of_answers_and_scores(tmp_path, capsys):
    out = tmp_path / "sus.csv"
    outcome = run_cli(["survey", "sus", "--out", out, "--seed", "3"], capsys, stdin=SUS_ANSWERS)
    assert outcome.code == 0, outcome.err
    table = pd.read_csv(out)
    items = table[table.kind == "item"]
    assert list(items.id) == [f"sus{i}" for i in range(1, 11)]
    assert list(items.raw) == [1, 2, 3, 4, 5, 1, 2, 3, 4, 5]
    assert list(items.score) == [1, 4, 3, 2, 5, 5, 2, 3, 4, 1]  # even items reverse-coded
    assert table[table.kind == "scale"].set_index("id").score.to_dict() == {"sus": 50.0}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sus.csv"]
    assert_refused(["survey", "sus", "--out", out], capsys, mentions=("already finished",))


def test_csv_out_resumes_from_the_answers_kept_while_under_way(tmp_path, capsys):
    out = tmp_path / "sus.csv"
    assert_refused(["survey", "sus", "--out", out, "--seed", "3"], capsys, stdin="1\n2\n",
                   mentions=("after 2 of 10 items", "sus.csv.partial.json"))
    assert not out.exists()
    outcome = run_cli(["survey", "sus", "--out", out], capsys, stdin=SUS_ANSWERS[4:])
    assert outcome.code == 0, outcome.err
    assert list(pd.read_csv(out).raw.dropna()) == [1, 2, 3, 4, 5, 1, 2, 3, 4, 5]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sus.csv"]


def test_json_out_writes_json(tmp_path, capsys):
    out = tmp_path / "sus.JSON"
    assert run_cli(["survey", "sus", "--out", out], capsys, stdin=SUS_ANSWERS).code == 0
    doc = json.loads(out.read_text())
    assert doc["finished"] is True and doc["scores"] == {"sus": 50.0}


@pytest.mark.parametrize("name", ["sus.txt", "sus", "sus.xlsx", "sus.csv.bak"])
def test_another_extension_is_refused_before_anything_is_written(name, tmp_path, capsys):
    assert_refused(["survey", "sus", "--out", tmp_path / name], capsys, stdin=SUS_ANSWERS,
                   mentions=(".json or .csv",))
    assert list(tmp_path.iterdir()) == []


def test_end_of_input_before_any_answer_writes_nothing(tmp_path, capsys):
    assert_refused(["survey", "sus", "--out", tmp_path / "a.json"], capsys, stdin="",
                   mentions=("end of input after 0 of 10 items", "nothing written"))
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("closed", [None, "closed"])
def test_a_closed_stdin_is_one_line_and_writes_nothing(closed, tmp_path, capsys, monkeypatch):
    stream = None
    if closed:
        stream = io.StringIO("1\n")
        stream.close()
    monkeypatch.setattr(sys, "stdin", stream)
    assert_refused(["survey", "sus", "--out", tmp_path / "a.json"], capsys,
                   mentions=("standard input is closed",))
    assert list(tmp_path.iterdir()) == []
