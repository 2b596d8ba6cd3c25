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
