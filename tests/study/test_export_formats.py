"""export --format wide (one row per participant) and xlsx (the tidy tables as sheets)."""

from __future__ import annotations

import pandas as pd
import pytest

from hitl_study import constants as C
from hitl_study.cli import main
from hitl_study.study.export_formats import wide_table
from hitl_study.study.protocol import load_protocol
from hitl_study.study.runner import run_session
from hitl_study.study.standin import StandInApparatus, StandInRespondent
from hitl_study.study.store import Store


@pytest.fixture
def study(protocol_file, tmp_path):
    data = tmp_path / "data"
    with Store(data) as store:
        for pid in ("P01", "P02"):
            run_session(load_protocol(protocol_file), store, pid, StandInApparatus(),
                        StandInRespondent(), synthetic=True)
    assert main(["export", "--data", str(data), "--out", str(tmp_path / "tidy")]) == 0
    return data


def test_wide_has_one_row_per_participant_and_the_cell_means(study, tmp_path, capsys):
    assert main(["export", "--data", str(study), "--format", "wide", "--out",
                 str(tmp_path / "wide")]) == 0
    wide = pd.read_csv(tmp_path / "wide" / "wide.csv")
    trials = pd.read_csv(tmp_path / "tidy" / "trials.csv")
    scores = pd.read_csv(tmp_path / "tidy" / "scores.csv")
    assert wide[C.PARTICIPANT].tolist() == ["P01", "P02"] and wide[C.SYNTHETIC].eq(1).all()
    for (pid, method, task), block in trials.groupby([C.PARTICIPANT, C.METHOD, C.TASK]):
        row = wide.set_index(C.PARTICIPANT).loc[pid]
        assert row[f"completion_time_s__{method}__{task}"] == pytest.approx(
            block[C.COMPLETION_TIME_S].mean())
        assert row[f"success__{method}__{task}"] == pytest.approx(block[C.SUCCESS].mean())
    for r in scores.itertuples():
        column = f"{r.form}_{r.scale}__{r.method}__{r.task}"
        assert wide.set_index(C.PARTICIPANT).at[r.participant, column] == pytest.approx(r.score)
    about = pd.read_csv(tmp_path / "wide" / "wide_dictionary.csv", keep_default_na=False)
    assert about["column"].tolist() == wide.columns.tolist()
    first = about.iloc[2]
    assert first["column"] == f"{first['measure']}__{first['method']}__{first['task']}"
    assert (tmp_path / "wide" / "data_dictionary.csv").is_file()
    assert (tmp_path / "wide" / "provenance.json").is_file()


def test_wide_table_of_example_tables():
    trials = pd.DataFrame({C.PARTICIPANT: ["P1", "P1", "P2", "P2"], C.METHOD: ["a", "a", "a", "b"],
                           C.TASK: ["t"] * 4, C.COMPLETION_TIME_S: [10.0, 20.0, 5.0, 7.0],
                           C.SUCCESS: [1, 0, 1, 1], C.SYNTHETIC: [0, 0, 0, 0]})
    scores = pd.DataFrame({C.PARTICIPANT: ["P2"], C.METHOD: ["b"], C.TASK: ["all"],
                           C.FORM: ["sus"], C.SCALE: ["sus"], C.SCORE: [72.5], C.SYNTHETIC: [0]})
    wide, about = wide_table(trials, scores)
    assert wide.columns.tolist() == [C.PARTICIPANT, C.SYNTHETIC, "completion_time_s__a__t",
                                     "completion_time_s__b__t", "success__a__t", "success__b__t",
                                     "sus_sus__b__all"]
    p1, p2 = wide.iloc[0], wide.iloc[1]
    assert p1["completion_time_s__a__t"] == 15.0 and p1["success__a__t"] == 0.5
    assert pd.isna(p1["completion_time_s__b__t"]) and pd.isna(p1["sus_sus__b__all"])
    assert p2["completion_time_s__b__t"] == 7.0 and p2["sus_sus__b__all"] == 72.5
    assert about["column"].tolist() == wide.columns.tolist()


def test_xlsx_holds_the_tidy_tables_as_sheets(study, tmp_path, capsys):
    assert main(["export", "--data", str(study), "--format", "xlsx", "--out",
                 str(tmp_path / "x")]) == 0
    sheets = pd.read_excel(tmp_path / "x" / "study.xlsx", sheet_name=None)
    assert set(sheets) == {"trials", "answers", "scores", "sessions", "methods", "data_dictionary"}
    tidy = pd.read_csv(tmp_path / "tidy" / "trials.csv")
    assert sheets["trials"].columns.tolist() == list(C.TRIAL_COLUMNS)
    assert sheets["trials"][C.COMPLETION_TIME_S].tolist() == tidy[C.COMPLETION_TIME_S].tolist()


def test_xlsx_without_openpyxl_names_the_extra(study, tmp_path, capsys, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "openpyxl", None)  # as if the extra were not installed
    assert main(["export", "--data", str(study), "--format", "xlsx", "--out",
                 str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "the 'xlsx' extra, pip install 'hitl_study[xlsx]'" in err
    assert not (tmp_path / "x").exists()


def test_unknown_format_lists_every_format(study, tmp_path, capsys):
    assert main(["export", "--data", str(study), "--format", "sav"]) == 2
    assert "--format 'sav': expected csv, parquet, wide, xlsx" in capsys.readouterr().err
