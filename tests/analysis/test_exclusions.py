"""``exclude:`` in the spec: participants left out of every test, listed with their reasons."""

from __future__ import annotations

from hitl_study.analysis.io import load_tables
from hitl_study.analysis.pipeline import run_statistics
from hitl_study.analysis.spec import AnalysisSpec, Exclusion
from tests.analysis.conftest import read_results, run_cli


def test_excluded_participants_leave_every_test(example_export):
    tables = load_tables(data=example_export, include_synthetic=True)
    spec = AnalysisSpec(exclude=(Exclusion(participant="P03", reason="protocol deviation"),
                                 Exclusion(participant="P07", reason="left early")))
    results = run_statistics(tables, spec).results
    assert results["n_participants"] == 10
    assert "P03" not in results["participants"] and "P07" not in results["participants"]
    assert results["anova"]["completion_time"]["n"] == 10
    assert all(c["n_blocks"] == 30 for c in results["cochran"])  # 10 participants x 3 trials
    assert results["excluded"] == [
        {"participant": "P03", "reason": "protocol deviation", "in_data": True},
        {"participant": "P07", "reason": "left early", "in_data": True}]
    # the same numbers as the data without those participants
    kept = tables.trials[~tables.trials["participant"].isin(["P03", "P07"])]
    tables.trials = kept
    tables.scores = tables.scores[~tables.scores["participant"].isin(["P03", "P07"])]
    plain = run_statistics(tables, AnalysisSpec()).results
    assert results["anova"]["completion_time"]["effects"] == plain["anova"]["completion_time"]["effects"]


def test_exclusions_in_report_and_results(example_export, tmp_path):
    spec = tmp_path / "spec.yaml"
    spec.write_text("exclude:\n  - {participant: P03, reason: fell asleep}\n", encoding="utf-8")
    out = tmp_path / "out"
    assert run_cli("analyze", "--data", example_export, "--spec", spec, "--out", out,
                   "--include-synthetic") == 0
    results = read_results(out)
    assert results["excluded"][0]["reason"] == "fell asleep" and results["n_participants"] == 11
    assert "P03: fell asleep" in (out / "results.md").read_text(encoding="utf-8")
    assert "<td>P03</td><td>fell asleep</td>" in (out / "report.html").read_text(encoding="utf-8")


def test_unknown_excluded_participant_names_file_line_key(example_export, tmp_path, capsys):
    spec = tmp_path / "spec.yaml"
    spec.write_text("alpha: 0.05\nexclude:\n  - {participant: P03, reason: a}\n"
                    "  - {participant: P99, reason: b}\n", encoding="utf-8")
    assert run_cli("analyze", "--data", example_export, "--spec", spec, "--out", tmp_path / "o",
                   "--include-synthetic") == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert err.startswith(f"error: {spec}:4: exclude.1.participant: participant 'P99' is not in "
                          "the data")
    assert not (tmp_path / "o").exists()


def test_excluding_someone_twice_is_refused(example_export, tmp_path, capsys):
    spec = tmp_path / "spec.yaml"
    spec.write_text("exclude:\n  - {participant: P03, reason: a}\n  - {participant: P03, reason: b}\n",
                    encoding="utf-8")
    assert run_cli("analyze", "--data", example_export, "--spec", spec, "--out", tmp_path / "o",
                   "--include-synthetic") == 2
    assert "each participant once" in capsys.readouterr().err
