"""Degenerate data never leaks exception text, ``nan`` or a significance it does not have.

Each dataset is analysed through the CLI with every figure (SVG, so that figure text is text), and
EVERY output file is searched: no exception name (``ZeroDivisionError``), ``Traceback``,
``division``, ``nan`` or ``inf`` where a number should be. Zero-variance comparisons say "not
computable" and get no p, no stars and no table mark.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hitl_study import constants as C
from hitl_study.analysis.example import make_example_study
from tests.analysis.conftest import read_results, run_cli, write_spec

LEAKS = re.compile(r"\b\w+(Error|Exception)\b|Traceback|division|\bnan\b|\binf\b", re.IGNORECASE)
METHOD_INDEX = {"cartesian": 0, "point_and_go": 1, "hitl_d": 2}


def _study(n: int, seed: int = 3) -> dict[str, pd.DataFrame]:
    return make_example_study(n, seed=seed, tasks=("unstack", "screwdriver"), n_trials=2)


def one_participant() -> dict:
    return _study(1)


def constant_differences() -> dict:
    """Two participants; each method's times, TLX and Likert differ from the focal by the same
    amount for everyone (zero variance of the paired differences); every trial succeeds."""
    t = _study(2)
    trials, scores = t["trials"], t["scores"]
    offset = trials[C.METHOD].map(METHOD_INDEX)
    trials[C.COMPLETION_TIME_S] = 60.0 - 10.0 * offset
    trials[C.SUCCESS], trials[C.TIMED_OUT] = 1, 0
    trials[C.MODE_SWITCHES] = 3 - offset
    tlx = scores[C.FORM] == "nasa_tlx"
    scores.loc[tlx, C.SCORE] = 70.0 - 10.0 * scores.loc[tlx, C.METHOD].map(METHOD_INDEX)
    scores.loc[scores[C.FORM] == "likert_teleop", C.SCORE] = 4
    return t


def all_failures_and_gaps() -> dict:
    """Four participants: every trial fails at the timeout, no mode switches recorded, and the
    focal method has no scores at all."""
    t = _study(4)
    trials = t["trials"]
    trials[C.SUCCESS], trials[C.TIMED_OUT], trials[C.COMPLETION_TIME_S] = 0, 1, 180.0
    trials[C.MODE_SWITCHES] = np.nan
    t["scores"] = t["scores"][t["scores"][C.METHOD] != "hitl_d"]
    return t


def all_success_one_constant_method() -> dict:
    """Three participants; all succeed; the Cartesian times are the same for everyone."""
    t = _study(3)
    trials = t["trials"]
    trials[C.SUCCESS], trials[C.TIMED_OUT] = 1, 0
    trials.loc[trials[C.METHOD] == "cartesian", C.COMPLETION_TIME_S] = 90.0
    return t


DATASETS = [one_participant, constant_differences, all_failures_and_gaps,
            all_success_one_constant_method]


def _analyse(tmp_path: Path, tables: dict, completion_time: str = "all", **figures) -> Path:
    export = tmp_path / "export"
    export.mkdir()
    tables["trials"].to_csv(export / "trials.csv", index=False)
    tables["scores"].to_csv(export / "scores.csv", index=False)
    spec = write_spec(tmp_path / "spec.yaml", completion_time=completion_time,
                      figures={"formats": ["svg"], "dpi": 30, **figures})
    out = tmp_path / "out"
    assert run_cli("analyze", "--data", export, "--spec", spec, "--out", out,
                   "--include-synthetic") == 0
    return out


@pytest.mark.parametrize("make", DATASETS, ids=[d.__name__ for d in DATASETS])
def test_no_exception_text_or_nan_in_any_output(tmp_path, make):
    out = _analyse(tmp_path, make())
    files = [p for p in out.rglob("*") if p.is_file()]
    assert {p.name for p in files} >= {"results.json", "results.md", "report.html"}
    for path in files:
        text = path.read_text(encoding="utf-8")
        if path.suffix == ".svg":  # matplotlib's own ids and style blocks are not numbers
            text = re.sub(r'(id|clip-path|href)="[^"]*"', "", text)
        leak = LEAKS.search(text)
        assert leak is None, (path.name, text[max(0, leak.start() - 80):leak.end() + 80])
    # "not computable" never comes with a p-value
    for line in (out / "results.md").read_text(encoding="utf-8").splitlines():
        if "not computable" in line and "Friedman" not in line:
            assert "p =" not in line and "p <" not in line, line


def test_zero_variance_differences_are_not_significant(tmp_path):
    out = _analyse(tmp_path, constant_differences())
    results = read_results(out)
    for metric in ("completion_time", "nasa_tlx", "mode_switches"):
        for entry in results["posthoc"][metric]:
            assert entry["t"] is None and entry["p"] is None and entry["p_adj"] is None, entry
            assert entry["note"] == "the paired differences have zero variance"
            assert entry["mean_diff"] != 0 and not entry["significant"]
    text = (out / "results.md").read_text(encoding="utf-8")
    assert "HITL-D vs Cartesian, Unstack Cubes: M = 40.00 vs 60.00, not computable (the paired " \
        "differences have zero variance) (holm, n = 2)." in text
    assert "t(1) = n/a" not in text  # resets (random here) still get their t tests
    markers = pd.read_csv(out / "figures" / "completion_time_box_markers.csv", keep_default_na=False)
    assert set(markers["marker"]) == {""} and set(markers["p_adj"]) == {""}
    svg = (out / "figures" / "completion_time_box.svg").read_text(encoding="utf-8")
    labels = [t.strip() for t in re.findall(r"<text[^>]*>([^<]*)</text>", svg)]
    assert "Cartesian" in " ".join(labels)  # figure text is searchable text
    assert not {"*", "**", "***"} & set(labels), labels
    table = pd.read_csv(out / "table.csv", keep_default_na=False)
    assert set(table.loc[table["metric"] != "success", "marks"]) == {""}


def test_successful_times_without_a_success_are_skipped_and_said(tmp_path):
    """``completion_time: successful`` on a study where every trial failed: no completion-time
    statistics and no box plot (nothing to plot), the report says why, the other figures as usual."""
    out = _analyse(tmp_path, all_failures_and_gaps(), completion_time="successful")
    figures = out / "figures"
    assert not list(figures.glob("completion_time_box*"))
    assert (figures / "nasa_tlx_box.svg").exists()
    page = (out / "report.html").read_text(encoding="utf-8")
    assert "Completion time (s): skipped, no values" in page
    assert "successful trials only (48 failed or unrecorded trials dropped" in page
    assert LEAKS.search(page) is None
