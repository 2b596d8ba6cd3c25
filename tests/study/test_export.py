"""Export: tidy tables with the documented columns, through the CLI."""

from __future__ import annotations

import json

import pandas as pd

from hitl_study import constants as C
from hitl_study.cli import main
from hitl_study.study.protocol import load_protocol
from hitl_study.study.runner import run_session
from hitl_study.study.standin import StandInApparatus, StandInRespondent
from hitl_study.study.store import Store


def test_export_writes_tidy_tables_dictionary_and_provenance(protocol_file, tmp_path, capsys):
    loaded = load_protocol(protocol_file)
    data = tmp_path / "data"
    with Store(data) as store:
        for pid in ("P01", "P02"):
            run_session(loaded, store, pid, StandInApparatus(), StandInRespondent(), synthetic=True)
    assert main(["export", "--data", str(data)]) == 0
    out = data / "export"
    trials = pd.read_csv(out / "trials.csv")
    answers = pd.read_csv(out / "answers.csv")
    scores = pd.read_csv(out / "scores.csv")
    assert tuple(trials.columns) == C.TRIAL_COLUMNS
    assert tuple(answers.columns) == C.ANSWER_COLUMNS
    assert tuple(scores.columns) == C.SCORE_COLUMNS
    assert len(trials) == 24 and trials[C.SYNTHETIC].eq(1).all()
    # every Likert item has raw 1..7 and equals its score (no reverse-coded items in the form)
    likert = answers[answers[C.FORM] == "likert_teleop"]
    assert likert[C.RAW].astype(int).between(1, 7).all()
    assert (likert[C.RAW].astype(float) == likert[C.SCORE]).all()
    sus = scores[scores[C.FORM] == "sus"]
    assert len(sus) == 2 * 3 and sus[C.SCORE].between(0, 100).all()
    dictionary = pd.read_csv(out / "data_dictionary.csv")
    for table, frame in (("trials", trials), ("answers", answers), ("scores", scores)):
        documented = set(dictionary.loc[dictionary.table == table, "column"])
        assert set(frame.columns) == documented
    provenance = json.loads((out / "provenance.json").read_text())
    assert provenance["protocol_hash"] == loaded.sha256
    assert set(provenance["sessions"]) == {"P01", "P02"}
    assert "trials: 24 rows" in capsys.readouterr().out
    assert main(["export", "--data", str(data), "--format", "parquet", "--out", str(tmp_path / "pq")]) == 0
    parquet = pd.read_parquet(tmp_path / "pq" / "trials.parquet")
    assert tuple(parquet.columns) == C.TRIAL_COLUMNS
    assert parquet[C.COMPLETION_TIME_S].tolist() == trials[C.COMPLETION_TIME_S].tolist()


def test_export_errors_are_one_line(tmp_path, capsys):
    assert main(["export", "--data", str(tmp_path / "missing")]) == 2
    assert main(["export", "--data", str(tmp_path)]) == 2
    assert main(["export", "--data", str(tmp_path), "--format", "xlsx"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and all(line.startswith("error: ") for line in err)


PILOT_FORM = """\
name: pilot_remarks
title: Pilot remarks
scoring: none
items:
  - id: remark
    type: text
    question: Any remark?
  - id: lean
    type: scale
    question: Which way did the robot lean?
    min: -1
    max: 1
    step: 0.5
    low_label: left
    high_label: right
"""
FORMULA = '=HYPERLINK("http://evil.example","click")'


class FormulaRespondent(StandInRespondent):
    """A participant who types a spreadsheet formula as a remark and answers -0.5 on the scale."""

    def fill(self, form, items, sink, experience, seed):
        from hitl_study.surveys import answer_programmatically

        if form.name != "pilot_remarks":
            return super().fill(form, items, sink, experience, seed)
        answers = {"remark": FORMULA, "lean": -0.5}
        answer_programmatically(form, {p.item.id: answers[p.item.id] for p in items}, sink,
                                items=items)


def _study_with_remarks(tmp_path, protocol_file):
    (tmp_path / "pilot_remarks.yaml").write_text(PILOT_FORM)
    text = protocol_file.read_text().replace("after_block: [likert_teleop]",
                                             "after_block: [pilot_remarks.yaml]")
    protocol_file.write_text(text)
    data = tmp_path / "data"
    with Store(data) as store:
        run_session(load_protocol(protocol_file), store, "P01", StandInApparatus(),
                    FormulaRespondent(), synthetic=True)
    return data


def test_text_cells_that_a_spreadsheet_would_run_are_neutralised_numbers_are_not(
        protocol_file, tmp_path, capsys):
    data = _study_with_remarks(tmp_path, protocol_file)
    assert main(["export", "--data", str(data)]) == 0
    text = (data / "export" / "answers.csv").read_text()
    assert "\n" + FORMULA not in text and ",=HYPERLINK" not in text and ',"=HYPERLINK' not in text
    answers = pd.read_csv(data / "export" / "answers.csv")
    remarks = answers[answers[C.ITEM] == "remark"]
    assert len(remarks) == 6 and (remarks[C.RAW] == "'" + FORMULA).all()
    lean = answers[answers[C.ITEM] == "lean"]
    assert lean[C.RAW].astype(float).eq(-0.5).all()
    for csv in (data / "export").glob("*.csv"):  # no cell of any table starts a formula
        for cell in pd.read_csv(csv, dtype=str, keep_default_na=False).to_numpy().ravel():
            assert not cell.startswith(("=", "@", "+")), (csv.name, cell)


def test_parquet_has_the_columns_and_dtypes_of_the_csv(protocol_file, tmp_path, capsys):
    data = _study_with_remarks(tmp_path, protocol_file)
    assert main(["export", "--data", str(data), "--out", str(tmp_path / "csv")]) == 0
    assert main(["export", "--data", str(data), "--out", str(tmp_path / "pq"),
                 "--format", "parquet"]) == 0
    names = {p.stem for p in (tmp_path / "pq").glob("*.parquet")}
    assert names == {"trials", "answers", "scores", "sessions", "methods"}
    for name in names:
        csv = pd.read_csv(tmp_path / "csv" / f"{name}.csv", low_memory=False)
        parquet = pd.read_parquet(tmp_path / "pq" / f"{name}.parquet")
        assert list(parquet.columns) == list(csv.columns), name
        assert dict(parquet.dtypes) == dict(csv.dtypes), name
    answers = pd.read_parquet(tmp_path / "pq" / "answers.parquet")
    assert set(answers.loc[answers[C.ITEM] == "remark", C.RAW]) == {FORMULA}  # not a spreadsheet


def test_a_complete_re_export_leaves_no_stale_file(protocol_file, tmp_path, capsys):
    data = _study_with_remarks(tmp_path, protocol_file)
    out = tmp_path / "out"
    assert main(["export", "--data", str(data), "--out", str(out), "--format", "parquet"]) == 0
    assert main(["export", "--data", str(data), "--out", str(out)]) == 0
    assert not list(out.glob("*.parquet"))
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [".hitl-study-output", "answers.csv", "data_dictionary.csv", "methods.csv",
         "provenance.json", "scores.csv", "sessions.csv", "trials.csv"])
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []
