"""Corpus: bad trial and score tables (CSV and parquet) given to ``hitl-study analyze``.

Each case writes a real export into tmp_path with one bad thing in it and runs the CLI: one line on
stderr naming the file, line (CSV; ``row N`` for parquet) and column, exit status 2, nothing
written to ``--out``.
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from hitl_study import constants as C
from tests.corpus.harness import assert_refused, run_cli
from tests.corpus.study_tables import row_of, study_tables, write_export

ROW = 3  # the data row a cell case changes: CSV line 5, parquet row 4


def _set(table: str, column: str, value: str, row: int = ROW):
    def change(tables):
        tables[table].loc[row, column] = value
    return change


def _tlx(value: str, scale: str = C.TLX_RAW):
    def change(tables):
        s = tables["scores"]
        s.loc[row_of(s, **{C.FORM: "nasa_tlx", C.SCALE: scale}), C.SCORE] = value
    return change


def _score(form: str, scale: str, value: str):
    def change(tables):
        s = tables["scores"]
        s.loc[row_of(s, **{C.FORM: form, C.SCALE: scale}), C.SCORE] = value
    return change


def _drop(table: str, column: str):
    def change(tables):
        tables[table] = tables[table].drop(columns=[column])
    return change


def _duplicate(table: str, row: int = ROW, **changes):
    def change(tables):
        frame = tables[table]
        copy = frame.iloc[[row]].copy()
        for column, value in changes.items():
            copy[column] = value
        tables[table] = pd.concat([frame, copy], ignore_index=True)
    return change


# (id, change, words the error line must hold); the file name and location are checked too
CELL_CASES = [
    ("success-7", _set("trials", C.SUCCESS, "7"), ("success", "value '7'", "expected 0 or 1")),
    ("success-negative", _set("trials", C.SUCCESS, "-1"), ("success", "0 or 1")),
    ("success-half", _set("trials", C.SUCCESS, "0.5"), ("success", "0 or 1")),
    ("success-word", _set("trials", C.SUCCESS, "yes"), ("success", "'yes'")),
    ("success-inf", _set("trials", C.SUCCESS, "inf"), ("success", "'inf'")),
    ("success-nan", _set("trials", C.SUCCESS, "nan"), ("success", "'nan'")),
    ("timed-out-2", _set("trials", C.TIMED_OUT, "2"), ("timed_out", "0 or 1")),
    ("time-negative", _set("trials", C.COMPLETION_TIME_S, "-3.5"), ("completion_time_s", ">= 0")),
    ("time-inf", _set("trials", C.COMPLETION_TIME_S, "inf"), ("completion_time_s", "finite")),
    ("time-minus-inf", _set("trials", C.COMPLETION_TIME_S, "-inf"), ("completion_time_s",)),
    ("time-Infinity", _set("trials", C.COMPLETION_TIME_S, "Infinity"), ("completion_time_s",)),
    ("time-nan", _set("trials", C.COMPLETION_TIME_S, "nan"), ("completion_time_s", "'nan'")),
    ("time-NaN", _set("trials", C.COMPLETION_TIME_S, "NaN"), ("completion_time_s", "'NaN'")),
    ("time-overflow", _set("trials", C.COMPLETION_TIME_S, "1e999"), ("completion_time_s",)),
    ("time-text", _set("trials", C.COMPLETION_TIME_S, "fast"), ("completion_time_s", "'fast'")),
    ("time-decimal-comma", _set("trials", C.COMPLETION_TIME_S, "12,5"), ("completion_time_s",)),
    ("resets-negative", _set("trials", C.RESETS_REQUIRED, "-1"), ("resets_required", ">= 0")),
    ("resets-fraction", _set("trials", C.RESETS_REQUIRED, "1.5"), ("resets_required", "whole")),
    ("resets-inf", _set("trials", C.RESETS_REQUESTED, "inf"), ("resets_requested",)),
    ("switches-negative", _set("trials", C.MODE_SWITCHES, "-2"), ("mode_switches", ">= 0")),
    ("switches-text", _set("trials", C.MODE_SWITCHES, "many"), ("mode_switches", "'many'")),
    ("trial-zero", _set("trials", C.TRIAL, "0"), ("trial", ">= 1")),
    ("trial-negative", _set("trials", C.TRIAL, "-1"), ("trial", ">= 1")),
    ("trial-fraction", _set("trials", C.TRIAL, "1.5"), ("trial", "whole")),
    ("trial-text", _set("trials", C.TRIAL, "first"), ("trial", "'first'")),
    ("synthetic-2", _set("trials", C.SYNTHETIC, "2"), ("synthetic", "0 or 1")),
    ("synthetic-word", _set("trials", C.SYNTHETIC, "maybe"), ("synthetic", "'maybe'")),
    ("participant-empty", _set("trials", C.PARTICIPANT, ""), ("participant", "empty")),
    ("participant-nan", _set("trials", C.PARTICIPANT, "nan"), ("participant", "missing value")),
    ("method-empty", _set("trials", C.METHOD, ""), ("method", "empty")),
    ("task-NULL", _set("trials", C.TASK, "NULL"), ("task", "missing value")),
    ("tlx-negative", _tlx("-40"), ("score", "value -40", "expected 0..100", "nasa_tlx/tlx_raw")),
    ("tlx-above", _tlx("140"), ("score", "expected 0..100")),
    ("tlx-weighted-above", _tlx("100.5", C.TLX_WEIGHTED), ("score", "tlx_weighted")),
    ("tlx-subscale-above", _duplicate("scores", 0, form="nasa_tlx", scale="mental", score="101"),
     ("score", "value 101", "nasa_tlx/mental")),
    ("likert-zero", _score("likert_teleop", "Confidence", "0"), ("score", "expected 1..7")),
    ("likert-eight", _score("likert_teleop", "Undo", "8"), ("score", "expected 1..7")),
    ("sus-above", _score("sus", C.SUS_SCORE, "120"), ("score", "expected 0..100", "sus/sus")),
    ("sus-negative", _score("sus", C.SUS_SCORE, "-5"), ("score", "expected 0..100")),
    ("score-inf", _tlx("inf"), ("score", "finite")),
    ("score-nan", _tlx("nan"), ("score", "'nan'")),
    ("score-text", _tlx("high"), ("score", "'high'")),
    ("score-empty", _tlx(""), ("score", "empty")),
    ("scale-unknown", _set("scores", C.SCALE, "tlx_fancy", 0), ("scale", "'tlx_fancy'",
                                                                "expected a scale of form")),
    ("scores-synthetic-5", _set("scores", C.SYNTHETIC, "5"), ("synthetic", "0 or 1")),
]

TABLE_CASES = [
    ("trials-no-participant", _drop("trials", C.PARTICIPANT), ("missing required column",
                                                               "participant")),
    ("trials-no-task", _drop("trials", C.TASK), ("missing required column", "task")),
    ("trials-no-trial", _drop("trials", C.TRIAL), ("missing required column", "trial")),
    ("scores-no-scale", _drop("scores", C.SCALE), ("missing required column", "scale")),
    ("scores-no-score", _drop("scores", C.SCORE), ("missing required column", "score")),
    ("trials-duplicate", _duplicate("trials"), ("duplicate trial", "each must appear once")),
    ("trials-duplicate-1.0", _duplicate("trials", 0, trial="1.0"), ("duplicate trial",)),
    ("scores-duplicate", _duplicate("scores"), ("duplicate score",)),
]


def _file_of(case_id: str) -> str:
    return "scores" if case_id.split("-")[0] in {"tlx", "likert", "sus", "score", "scale",
                                                   "scores"} else "trials"


def _run(tmp_path, capsys, change, fmt: str, mentions) -> str:
    tables = study_tables()
    change(tables)
    export = write_export(tmp_path / "export", tables, fmt)
    out = tmp_path / "out"
    line = assert_refused(["analyze", "--data", export, "--out", out], capsys, mentions=mentions)
    assert not out.exists()
    return line


@pytest.mark.parametrize("case_id, change, mentions", CELL_CASES, ids=[c[0] for c in CELL_CASES])
def test_bad_cell_csv(tmp_path, capsys, case_id, change, mentions):
    line = _run(tmp_path, capsys, change, "csv", mentions)
    table = _file_of(case_id)
    # the file, its line (header = line 1) and the column, compiler style
    assert f"{tmp_path / 'export' / table}.csv:" in line
    location = line.split(f"{table}.csv:", 1)[1].split(":", 1)[0]
    assert location.isdigit() and int(location) >= 2, line


PARQUET_CASES = [c for c in CELL_CASES if c[0] in {
    "success-7", "time-negative", "time-inf", "time-nan", "time-text", "resets-fraction",
    "trial-zero", "participant-empty", "tlx-negative", "likert-eight", "score-inf",
    "scale-unknown"}]


@pytest.mark.parametrize("case_id, change, mentions", PARQUET_CASES,
                         ids=[c[0] for c in PARQUET_CASES])
def test_bad_cell_parquet(tmp_path, capsys, case_id, change, mentions):
    line = _run(tmp_path, capsys, change, "parquet", mentions)
    assert f"{tmp_path / 'export' / _file_of(case_id)}.parquet: row " in line


@pytest.mark.parametrize("case_id, change, mentions", TABLE_CASES, ids=[c[0] for c in TABLE_CASES])
@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_bad_table(tmp_path, capsys, case_id, change, mentions, fmt):
    line = _run(tmp_path, capsys, change, fmt, mentions)
    assert f"{_file_of(case_id)}.{fmt}" in line


def test_parquet_typed_columns(tmp_path, capsys):
    """A parquet file with real float columns: ``inf`` and a null id are refused by row."""
    tables = {name: frame.copy() for name, frame in study_tables().items()}
    trials = tables["trials"]
    trials[C.COMPLETION_TIME_S] = trials[C.COMPLETION_TIME_S].astype(float)
    trials.loc[1, C.COMPLETION_TIME_S] = float("inf")
    write_export(tmp_path / "export", tables, "parquet")
    assert_refused(["analyze", "--data", tmp_path / "export", "--out", tmp_path / "out"], capsys,
                   mentions=("trials.parquet: row 2, completion_time_s", "value 'inf'"))
    trials.loc[1, C.COMPLETION_TIME_S] = 10.0
    trials[C.PARTICIPANT] = trials[C.PARTICIPANT].astype(object)
    trials.loc[0, C.PARTICIPANT] = None
    write_export(tmp_path / "export", tables, "parquet")
    assert_refused(["analyze", "--data", tmp_path / "export", "--out", tmp_path / "out"], capsys,
                   mentions=("trials.parquet: row 1, participant", "empty"))


RAW_TRIALS = [
    ("empty-file", b"", ("empty file",)),
    ("header-only", b"participant,method,task,trial\n", ("no trials",)),
    ("blank-line-inside", b"participant,method,task,trial\nP01,a,t,1\n\nP02,a,t,1\n",
     ("trials.csv:3", "empty")),
    ("duplicate-header", b"participant,method,task,trial,success,success\nP01,a,t,1,1,0\n",
     ("trials.csv:1", "success", "more than once")),
    ("ragged-row", b"participant,method,task,trial\nP01,a,t,1\nP02,a,t,1,9,9\n",
     ("not a readable CSV file",)),
    ("binary", bytes(range(256)) * 4, ("trials.csv",)),
    ("latin-1", "participant,method,task,trial\nJos\xe9,a,t,1\n".encode("latin-1"),
     ("not a readable CSV file",)),
    ("semicolons", b"participant;method;task;trial\nP01;a;t;1\n", ("missing required column",)),
    ("only-newlines", b"\n\n\n", ("trials.csv",)),
]


@pytest.mark.parametrize("case_id, content, mentions", RAW_TRIALS, ids=[c[0] for c in RAW_TRIALS])
def test_raw_trials_file(tmp_path, capsys, case_id, content, mentions):
    (tmp_path / "trials.csv").write_bytes(content)
    assert_refused(["analyze", "--trials", tmp_path / "trials.csv", "--out", tmp_path / "out"],
                   capsys, mentions=mentions)
    assert not (tmp_path / "out").exists()


RAW_PARQUET = [
    ("not-parquet", b"participant,method\nP01,a\n"),
    ("empty-parquet", b""),
    ("truncated-parquet", None),
]


@pytest.mark.parametrize("case_id, content", RAW_PARQUET, ids=[c[0] for c in RAW_PARQUET])
def test_unreadable_parquet(tmp_path, capsys, case_id, content):
    if content is None:
        write_export(tmp_path / "good", None, "parquet")
        content = (tmp_path / "good" / "trials.parquet").read_bytes()[:-40]
    (tmp_path / "trials.parquet").write_bytes(content)
    assert_refused(["analyze", "--trials", tmp_path / "trials.parquet", "--out",
                    tmp_path / "out"], capsys, mentions=("trials.parquet", "parquet"))


def test_parquet_without_rows(tmp_path, capsys):
    tables = study_tables()
    tables["trials"] = tables["trials"].iloc[0:0]
    write_export(tmp_path / "export", tables, "parquet")
    assert_refused(["analyze", "--data", tmp_path / "export", "--out", tmp_path / "out"], capsys,
                   mentions=("trials.parquet", "no trials"))


def _spec(tmp_path, text: str):
    path = tmp_path / "spec.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def test_likert_outside_the_spec_range(tmp_path, capsys):
    """A form no registry knows is checked against the spec's likert min..max."""
    tables = study_tables()
    s = tables["scores"]
    s.loc[s[C.FORM] == "likert_teleop", C.FORM] = "wine"
    s.loc[row_of(s, **{C.FORM: "wine", C.SCALE: "Easier"}), C.SCORE] = "11"
    export = write_export(tmp_path / "export", tables)
    spec = _spec(tmp_path, "likert: {form: wine, min: 1, max: 10}\n")
    assert_refused(["analyze", "--data", export, "--spec", spec, "--out", tmp_path / "out"],
                   capsys, mentions=("scores.csv:", "score: value 11, expected 1..10", "wine"))


@pytest.mark.parametrize("where", ["data", "files"])
def test_all_synthetic_without_the_flag(tmp_path, capsys, where):
    export = write_export(tmp_path / "export", study_tables(synthetic=1))
    source = (["--data", export] if where == "data" else
              ["--trials", export / "trials.csv", "--scores", export / "scores.csv"])
    assert_refused(["analyze", *source, "--out", tmp_path / "out"], capsys,
                   mentions=("synthetic", "--include-synthetic"))


DIRECTORY_CASES = [
    ("no-directory", lambda d: d / "missing", ("no such directory",)),
    ("a-file", lambda d: (d / "file.txt", (d / "file.txt").write_text("x"))[0],
     ("not a directory",)),
    ("no-trials", lambda d: (d / "e", (d / "e").mkdir())[0], ("no trials.csv",)),
]


@pytest.mark.parametrize("case_id, make, mentions", DIRECTORY_CASES,
                         ids=[c[0] for c in DIRECTORY_CASES])
def test_bad_data_directory(tmp_path, capsys, case_id, make, mentions):
    assert_refused(["analyze", "--data", make(tmp_path), "--out", tmp_path / "out"], capsys,
                   mentions=mentions)


def test_both_formats_in_one_export(tmp_path, capsys):
    write_export(tmp_path / "export", None, "csv")
    write_export(tmp_path / "export", None, "parquet")
    assert_refused(["analyze", "--data", tmp_path / "export", "--out", tmp_path / "out"], capsys,
                   mentions=("both trials.csv and trials.parquet",))


@pytest.mark.parametrize("content", ["{not json", "[1, 2]", "\xff"])
def test_bad_provenance(tmp_path, capsys, content):
    export = write_export(tmp_path / "export")
    (export / "provenance.json").write_text(content, encoding="latin-1")
    assert_refused(["analyze", "--data", export, "--out", tmp_path / "out"], capsys,
                   mentions=("provenance.json",))


@pytest.mark.parametrize("option", ["--trials", "--scores"])
def test_input_is_a_directory(tmp_path, capsys, option):
    export = write_export(tmp_path / "export")
    args = (["--trials", tmp_path] if option == "--trials" else
            ["--trials", export / "trials.csv", "--scores", tmp_path])
    assert_refused(["analyze", *args, "--out", tmp_path / "out"], capsys, mentions=("not a file",))


def _out_cases(tmp_path):
    export = write_export(tmp_path / "export")
    (tmp_path / "file").write_text("keep me")
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "thesis.tex").write_text("keep me")
    return export, {
        "out-is-a-file": lambda: (tmp_path / "file", ("is a file", "not a directory")),
        "out-under-a-file": lambda: (tmp_path / "file" / "out", ("is a file", "not a directory")),
        "out-holds-other-files": lambda: (tmp_path / "mine", "did not write"),
        "out-is-the-export": lambda: (export, "did not write"),
        # an export written by hitl-study carries the output marker, yet holds the inputs
        "out-is-a-marked-export": lambda: (_marked(export), "holds the input"),
        "out-above-the-export": lambda: (_marked(tmp_path), "holds the input"),
    }


def _marked(directory):
    from hitl_study.atomic import MARKER

    (directory / MARKER).write_text("")
    return directory


@pytest.mark.parametrize("case_id", ["out-is-a-file", "out-under-a-file", "out-holds-other-files",
                                     "out-is-the-export", "out-is-a-marked-export",
                                     "out-above-the-export"])
def test_bad_out(tmp_path, capsys, case_id):
    export, cases = _out_cases(tmp_path)
    out, words = cases[case_id]()
    line = assert_refused(["analyze", "--data", export, "--out", out], capsys)
    # the shared atomic module words it (either of these); the case is about one line, exit 2
    assert any(w in line for w in ((words,) if isinstance(words, str) else words)), line
    assert (tmp_path / "file").read_text() == "keep me"
    assert (tmp_path / "mine" / "thesis.tex").read_text() == "keep me"
    assert (export / "trials.csv").exists()


def test_the_base_export_is_accepted(tmp_path, capsys):
    """The cases above fail for their one change: the unchanged export analyses."""
    export = write_export(tmp_path / "export")
    outcome = run_cli(["analyze", "--data", export, "--out", tmp_path / "out"], capsys)
    assert outcome.code == 0, outcome.err
    results = json.loads((tmp_path / "out" / "results.json").read_text(encoding="utf-8"))
    assert results["synthetic"] == {"real": 2, "synthetic": 0, "participants": [], "total": 2}
    assert results["notes"] == []


@pytest.mark.skipif(not Path("/sys/kernel").is_dir(), reason="needs Linux sysfs")
def test_out_cannot_be_created(tmp_path, capsys):
    """A parent no one may write into, root included (sysfs refuses mkdir): one line, and the
    statistics' work is not done before that is known."""
    export = write_export(tmp_path / "export")
    out = Path("/sys/hitl-study-analysis-out")
    assert_refused(["analyze", "--data", export, "--out", out], capsys,
                   mentions=("/sys", "cannot create it in /sys"))
    assert not out.exists()
