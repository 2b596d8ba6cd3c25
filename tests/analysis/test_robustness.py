"""Unbalanced and partial inputs: who is dropped is said, absent metrics are skipped, pairing is by id."""

from __future__ import annotations

import pandas as pd
import pytest

from hitl_study import constants as C
from hitl_study.analysis.io import load_tables
from hitl_study.analysis.pipeline import run_statistics
from hitl_study.analysis.spec import AnalysisSpec, Baseline
from tests.analysis.conftest import read_results, run_cli


def _without_cell(frame: pd.DataFrame, participant: str, method: str, task: str) -> pd.DataFrame:
    gone = (frame[C.PARTICIPANT] == participant) & (frame[C.METHOD] == method) & (frame[C.TASK] == task)
    return frame[~gone]


def test_unbalanced_participant_is_dropped_and_named(example_tables, tmp_path, capsys):
    _without_cell(example_tables["trials"], "P03", "hitl_d", "unstack").to_csv(
        tmp_path / "trials.csv", index=False)
    _without_cell(example_tables["scores"], "P03", "hitl_d", "unstack").to_csv(
        tmp_path / "scores.csv", index=False)
    out = tmp_path / "out"
    assert run_cli("analyze", "--trials", tmp_path / "trials.csv", "--scores",
                   tmp_path / "scores.csv", "--out", out, "--include-synthetic") == 0
    assert "dropped from some tests: P03" in capsys.readouterr().err
    results = read_results(out)
    anova = results["anova"]["completion_time"]
    assert anova["n"] == 11 and "P03" not in anova["participants"]
    assert anova["dropped"] == [{"participant": "P03", "reason": "no data for hitl_d × unstack"}]
    posthoc = {(e["row"], e["baseline"]): e for e in results["posthoc"]["completion_time"]}
    assert posthoc[("unstack", "cartesian")]["n"] == 11
    assert posthoc[("screwdriver", "cartesian")]["n"] == 12  # P03 is complete there
    assert posthoc[("Overall", "cartesian")]["n"] == 11
    cochran = {e["row"]: e for e in results["cochran"]}
    assert cochran["unstack"]["n_blocks"] == 11 * 3 and cochran["screwdriver"]["n_blocks"] == 36
    assert {d["participant"] for d in cochran["unstack"]["dropped"]} == {"P03"}
    assert {d["participant"] for d in results["dropped"]} == {"P03"}
    page = (out / "report.html").read_text(encoding="utf-8")
    dropped_section = page[page.index("<h2>Dropped participants</h2>"):]
    assert "P03" in dropped_section and "no data for hitl_d × unstack" in dropped_section
    assert "P03" in (out / "results.md").read_text(encoding="utf-8").split("## Dropped participants")[1]


def test_row_order_does_not_matter(example_export, example_tables, tmp_path):
    """Paired tests pair by participant id: shuffling the rows changes no number."""
    shuffled = example_tables["trials"].sample(frac=1.0, random_state=3)
    shuffled.to_csv(tmp_path / "trials.csv", index=False)
    example_tables["scores"].sample(frac=1.0, random_state=4).to_csv(tmp_path / "scores.csv", index=False)
    a = run_statistics(load_tables(data=example_export, include_synthetic=True), AnalysisSpec()).results
    b = run_statistics(load_tables(trials=tmp_path / "trials.csv", scores=tmp_path / "scores.csv",
                                   include_synthetic=True),
                       AnalysisSpec()).results
    for key in ("anova", "posthoc", "cochran", "mcnemar", "friedman", "wilcoxon", "table"):
        assert _rounded(a[key]) == _rounded(b[key]), key


def _rounded(value):
    """Floats to 9 significant digits (summation order may change the last bits)."""
    if isinstance(value, float):
        return float(f"{value:.9g}")
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_rounded(v) for v in value]
    return value


def test_only_completion_times(example_tables, tmp_path):
    trials = example_tables["trials"][[C.PARTICIPANT, C.METHOD, C.TASK, C.TRIAL, C.COMPLETION_TIME_S]]
    trials.to_csv(tmp_path / "trials.csv", index=False)
    out = tmp_path / "out"
    assert run_cli("analyze", "--trials", tmp_path / "trials.csv", "--out", out) == 0
    results = read_results(out)
    assert list(results["anova"]) == ["completion_time"]
    skipped = " | ".join(results["skipped"])
    for what in ("NASA-TLX (/100): skipped, no scores table", "Resets per trial: skipped",
                 "Success rate (%): skipped", "Likert (likert_teleop): skipped"):
        assert skipped.count(what) == 1, what
    table = pd.read_csv(out / "table.csv")
    assert set(table["metric"]) == {"completion_time"}
    assert (out / "figures" / "completion_time_box.png").exists()
    assert not (out / "figures" / "nasa_tlx_box.png").exists()


def test_partial_resets_columns_noted(example_export, tmp_path):
    tables = load_tables(data=example_export, include_synthetic=True)
    tables.trials = tables.trials.drop(columns=[C.RESETS_REQUESTED])
    results = run_statistics(tables, AnalysisSpec()).results
    assert results["notes"] == ["Resets per trial: uses resets_required only (resets_requested absent)"]
    assert results["anova"]["resets"]["columns"] == [C.RESETS_REQUIRED]


def test_marks_are_direction_aware(example_export):
    """Cartesian is the slowest method: as focal it earns no completion-time marks, unless the
    spec says higher times are better."""
    tables = load_tables(data=example_export, include_synthetic=True)
    base = AnalysisSpec(focal="cartesian", baselines=(Baseline(method="point_and_go", mark="bold"),
                                                     Baseline(method="hitl_d", mark="underline")))
    frame = run_statistics(tables, base).table.frame
    time_marks = frame[(frame["metric"] == "completion_time") & (frame["method"] == "cartesian")]["marks"]
    assert set(time_marks) == {""}
    metrics = tuple(m.model_copy(update={"better": "higher"}) if m.name == "completion_time" else m
                    for m in base.metrics)
    flipped = run_statistics(tables, base.model_copy(update={"metrics": metrics}))
    overall = flipped.table.frame.query("metric == 'completion_time' and method == 'cartesian' "
                                        "and row == 'Overall'")["marks"].iloc[0]
    assert overall == "bold;underline"
    entry = next(e for e in flipped.results["posthoc"]["completion_time"]
                 if e["row"] == "Overall" and e["baseline"] == "hitl_d")
    assert entry["mean_diff"] > 0 and entry["better"] and entry["significant"]


def test_degenerate_data_reports_na(tmp_path):
    """One task, constant success and mode switches, identical Likert answers, TLX once per method:
    every test that is undefined says "not computable" (no p) instead of failing, and the rest
    still runs."""
    from hitl_study.analysis.example import make_example_study
    from hitl_study.analysis.io import StudyTables
    from hitl_study.analysis.pipeline import analyze

    t = make_example_study(5, seed=2, tasks=("unstack",), n_trials=2)
    t["trials"][C.SUCCESS] = 1
    t["trials"][C.MODE_SWITCHES] = 0
    scores = t["scores"]
    scores.loc[scores[C.FORM] == "nasa_tlx", C.TASK] = C.ALL_TASKS
    scores = scores.drop_duplicates([C.PARTICIPANT, C.METHOD, C.TASK, C.FORM, C.SCALE])
    scores.loc[scores[C.FORM] == "likert_teleop", C.SCORE] = 4
    results = analyze(StudyTables(t["trials"], scores), AnalysisSpec(), tmp_path).results
    assert [e["effect"] for e in results["anova"]["completion_time"]["effects"]] == ["method"]
    switches = results["anova"]["mode_switches"]["effects"][0]
    assert switches["F"] is None and switches["p"] is None
    assert results["cochran"][0]["Q"] is None
    assert {w["note"] for w in results["wilcoxon"]} == {"all paired differences are zero: no test"}
    tlx = results["anova"]["nasa_tlx"]
    assert tlx["factors"]["task"] == [C.ALL_TASKS] and tlx["effects"][0]["F"] > 0
    text = (tmp_path / "results.md").read_text(encoding="utf-8")
    assert "Main effect of method: not computable (no variance within participants" in text
    assert "Cochran's Q, Unstack Cubes: Q not computable (too few complete blocks, or success " \
        "does not vary)" in text
    assert "= n/a" not in text
    assert "t not computable" not in text and text.count("the paired differences have zero "
                                                       "variance") == 4  # mode switches
    assert (tmp_path / "report.html").exists()


def test_two_participants_too_few_for_the_two_way_anova(tmp_path):
    """A pilot with two participants: Mauchly's test is undefined for 3 x 3 cells; the ANOVA
    says why, and the table, figures and report are still written."""
    from hitl_study.analysis.example import write_example_study

    export = write_example_study(tmp_path / "export", n_participants=2, seed=4)
    assert run_cli("analyze", "--data", export, "--out", tmp_path / "out",
                   "--include-synthetic") == 0
    anova = read_results(tmp_path / "out")["anova"]["completion_time"]
    assert anova["n"] == 2 and anova["effects"] == []
    assert anova["error"].startswith("not computable with n = 2 participants")
    assert (tmp_path / "out" / "report.html").exists()
    assert (tmp_path / "out" / "table.md").exists()


def test_likert_items_absent_from_the_scores_are_skipped(example_export):
    """A spec whose Likert items are not in the data skips the family (it drew an empty radar
    and failed before)."""
    from hitl_study.analysis.spec import LikertSpec

    tables = load_tables(data=example_export, include_synthetic=True)
    spec = AnalysisSpec(likert=LikertSpec(items=("Comfort",)))
    stats = run_statistics(tables, spec)
    assert stats.results["friedman"] == [] and "likert" not in stats.cells
    assert "Likert (likert_teleop): skipped, none of its items (Comfort) in scores" in \
        stats.results["skipped"]
