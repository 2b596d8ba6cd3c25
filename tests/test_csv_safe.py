"""Formula-safe CSV: text a spreadsheet would run gets a leading quote; numbers stay numbers."""

from __future__ import annotations

import pandas as pd
import pytest

from hitl_study.csv_safe import neutralise_formulas, write_csv


@pytest.mark.parametrize("text", ["=1+1", "+1+1", "-1+1", "@SUM(A1)", "\t=1", "\r=1",
                                  "-cmd|' /C calc'!A0", "=HYPERLINK(\"http://x\")", "+", "-"])
def test_text_that_starts_a_formula_is_quoted(text):
    assert neutralise_formulas(pd.DataFrame({"c": [text]}))["c"][0] == "'" + text


@pytest.mark.parametrize("text", ["-0.5", "+3", "-1e-3", "12", "ok", "a=b", "", "'=already"])
def test_plain_numbers_and_harmless_text_are_kept(text):
    assert neutralise_formulas(pd.DataFrame({"c": [text]}))["c"][0] == text


def test_numeric_columns_and_mixed_answers_keep_their_values_and_types(tmp_path):
    frame = pd.DataFrame({"time_s": [-0.5, 2.0], "n": [-1, 3],
                          "raw": pd.Series([3, "=cmd"], dtype=object)})
    safe = neutralise_formulas(frame)
    assert safe.dtypes.to_dict() == frame.dtypes.to_dict()
    assert safe["raw"].tolist() == [3, "'=cmd"] and frame["raw"].tolist() == [3, "=cmd"]
    write_csv(frame, tmp_path / "t.csv")
    assert (tmp_path / "t.csv").read_text() == "time_s,n,raw\n-0.5,-1,3\n2.0,3,'=cmd\n"
