"""Descriptives, median [IQR] cells, the Likert table, the assumption footnote and the new tests.

Reference values: numpy (descriptives, quartiles = R's type 7), pingouin ``sphericity`` /
``epsilon`` and scipy ``shapiro`` (assumptions, recomputed here independently of the pipeline),
R's ``friedman.test`` on pingouin's wine data (Q = 2, p = .368, Kendall W = .083).
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pingouin as pg
import pytest
from scipy import stats

from hitl_study import constants as C
from hitl_study.analysis import apa
from hitl_study.analysis import names as N
from hitl_study.analysis.descriptives import descriptives
from tests.analysis.conftest import read_results, run_cli, write_spec
from tests.analysis.test_reference import WINE

METRICS = [
    {"name": "completion_time", "label": "Completion time (s)", "source": "trials",
     "columns": [C.COMPLETION_TIME_S], "summary": "median_iqr"},
    {"name": "nasa_tlx", "label": "NASA-TLX (/100)", "source": "scores", "form": "nasa_tlx",
     "scale": C.TLX_RAW, "summary": "mean_sd"},
]
FIGURES_OFF = {"boxplots": [], "bars": None, "radar": False}


def test_descriptives_against_numpy():
    cells = pd.DataFrame({C.PARTICIPANT: ["a", "b", "c", "d"] * 2, C.METHOD: ["m"] * 8,
                          C.TASK: ["t1"] * 4 + ["t2"] * 4,
                          N.VALUE: [3.0, 7.5, 1.0, 4.0, 10.0, 2.0, 6.0, 8.5]})
    table = descriptives({"x": cells}, ["m"], {"x": ["t1", "t2"]})
    assert list(table.columns) == list(N.DESCRIPTIVE_COLUMNS)
    for task, values in (("t1", [3.0, 7.5, 1.0, 4.0]), ("t2", [10.0, 2.0, 6.0, 8.5]),
                         (N.OVERALL, [6.5, 4.75, 3.5, 6.25])):  # per-participant task means
        row = table[table["task"] == task].iloc[0]
        x = np.array(values)
        assert row["n"] == 4
        assert row["mean"] == pytest.approx(x.mean()) and row["sd"] == pytest.approx(x.std(ddof=1))
        assert row["se"] == pytest.approx(x.std(ddof=1) / 2)
        assert [row["q1"], row["median"], row["q3"]] == pytest.approx(
            np.percentile(x, [25, 50, 75]))
        assert (row["min"], row["max"]) == (x.min(), x.max())
    # R: quantile(c(3, 7.5, 1, 4), c(.25, .75)) -> 2.5, 4.875 (type 7)
    first = table[table["task"] == "t1"].iloc[0]
    assert (first["q1"], first["q3"]) == pytest.approx((2.5, 4.875))


@pytest.fixture(scope="module")
def rich_out(example_export, tmp_path_factory):
    out = tmp_path_factory.mktemp("rich") / "out"
    spec = write_spec(out.parent / "spec.yaml", metrics=METRICS, likert_table=True,
                      figures=FIGURES_OFF)
    assert run_cli("analyze", "--data", example_export, "--spec", spec, "--out", out,
                   "--include-synthetic") == 0
    return out


def _cell_means(example_tables) -> pd.DataFrame:
    trials = example_tables["trials"]
    return (trials.groupby([C.PARTICIPANT, C.METHOD, C.TASK])[C.COMPLETION_TIME_S].mean()
            .rename(N.VALUE).reset_index())


def test_median_iqr_cells_and_descriptives_csv(rich_out, example_tables):
    cells = _cell_means(example_tables)
    values = cells[(cells[C.METHOD] == "hitl_d") & (cells[C.TASK] == "unstack")][N.VALUE]
    q1, median, q3 = np.percentile(values, [25, 50, 75])
    table = pd.read_csv(rich_out / "table.csv")
    row = table[(table["metric"] == "completion_time") & (table["method"] == "hitl_d")
                & (table["row"] == "unstack")].iloc[0]
    assert row["cell"] == f"{median:.1f} [{q1:.1f}, {q3:.1f}]" and row["summary"] == "median_iqr"
    md = (rich_out / "table.md").read_text(encoding="utf-8")
    assert f"{median:.1f} [{q1:.1f}, {q3:.1f}]" in md
    assert "Completion time (s): median [IQR]; NASA-TLX (/100): mean ± SD" in md
    tlx = table[(table["metric"] == "nasa_tlx") & (table["method"] == "cartesian")
                & (table["row"] == "screwdriver")].iloc[0]
    assert tlx["cell"] == f"{tlx['mean']:.1f} ± {tlx['sd']:.1f}"
    described = pd.read_csv(rich_out / "descriptives.csv")
    assert list(described.columns) == list(N.DESCRIPTIVE_COLUMNS)
    d = described[(described["metric"] == "completion_time") & (described["method"] == "hitl_d")
                  & (described["task"] == "unstack")].iloc[0]
    assert (d["q1"], d["median"], d["q3"]) == pytest.approx((q1, median, q3))
    assert (d["mean"], d["sd"], d["n"]) == pytest.approx((values.mean(), values.std(ddof=1), 12))
    assert set(described["metric"]) == {"completion_time", "nasa_tlx", "success"}


def test_assumptions_footnote_and_report(rich_out, example_tables):
    results = read_results(rich_out)
    checks = results["assumptions"]["completion_time"]
    cells = _cell_means(example_tables)
    # independent recomputation: pingouin's Mauchly test and GG epsilon for the method effect
    method_means = cells.groupby([C.PARTICIPANT, C.METHOD])[N.VALUE].mean().reset_index()
    spher = pg.sphericity(method_means, dv=N.VALUE, within=C.METHOD, subject=C.PARTICIPANT)
    eps = pg.epsilon(method_means, dv=N.VALUE, within=C.METHOD, subject=C.PARTICIPANT)
    method = next(e for e in checks["sphericity"] if e["effect"] == "method")
    assert method["mauchly_W"] == pytest.approx(spher.W, abs=1e-6)
    assert method["mauchly_p"] == pytest.approx(spher.pval, abs=1e-6)
    assert method["eps"] == pytest.approx(eps, abs=1e-6)
    # Shapiro-Wilk on y - participant mean - cell mean + grand mean
    resid = (cells[N.VALUE] - cells.groupby(C.PARTICIPANT)[N.VALUE].transform("mean")
             - cells.groupby([C.METHOD, C.TASK])[N.VALUE].transform("mean") + cells[N.VALUE].mean())
    shapiro = stats.shapiro(resid.to_numpy())
    assert checks["normality"]["W"] == pytest.approx(shapiro.statistic, abs=1e-9)
    assert checks["normality"]["p"] == pytest.approx(shapiro.pvalue, abs=1e-9)
    assert checks["normality"]["n"] == 108
    note = (f"Completion time (s) (RM ANOVA): Mauchly method W = {apa.bounded(spher.W)}, "
            f"{apa.p_value(spher.pval)}, ε = {apa.bounded(eps)};")
    shapiro_text = (f"Shapiro-Wilk on the residuals W = {apa.bounded(shapiro.statistic, 3)}, "
                    f"{apa.p_value(shapiro.pvalue)} (n = 108)")
    for name in ("table.md", "table.tex", "report.html", "results.md"):
        text = (rich_out / name).read_text(encoding="utf-8")
        if name == "table.tex":  # symbols as LaTeX
            assert "ε" not in text and r"$\varepsilon$" in text
            text = text.replace(r"$\varepsilon$", "ε").replace(r"$\times$", "×")
        assert shapiro_text in text, name
        if name != "results.md":
            assert "Assumptions of the RM ANOVA" in text and note in text.replace(r"\%", "%"), name
    report = (rich_out / "report.html").read_text(encoding="utf-8")
    assert "<h2>Assumptions of the RM ANOVA</h2>" in report and "<h2>Likert items</h2>" in report


def test_effect_size_intervals_in_results(rich_out):
    results = read_results(rich_out)
    method = next(e for e in results["anova"]["completion_time"]["effects"]
                  if e["effect"] == "method")
    assert method["np2_ci_level"] == pytest.approx(0.90)
    assert method["np2_ci_low"] < method["np2"] < method["np2_ci_high"]
    post = results["posthoc"]["completion_time"][0]
    assert post["g_ci_low"] < post["g"] < post["g_ci_high"] and post["ci_level"] == 0.95
    w = next(w for w in results["wilcoxon"] if w["rbc"] is not None and abs(w["rbc"]) < 1)
    assert w["rbc_ci_low"] < w["rbc"] < w["rbc_ci_high"]
    text = (rich_out / "results.md").read_text(encoding="utf-8")
    assert f"ηp² = {apa.bounded(method['np2'])}, 90% CI [{apa.bounded(method['np2_ci_low'])}, " \
        f"{apa.bounded(method['np2_ci_high'])}]" in text
    assert f"g = {apa.number(post['g'])}, 95% CI [{apa.number(post['g_ci_low'])}, " in text


def test_likert_table_median_iqr(rich_out, example_tables):
    scores = example_tables["scores"]
    values = scores[(scores[C.FORM] == "likert_teleop") & (scores[C.SCALE] == "Intuitive")
                    & (scores[C.METHOD] == "point_and_go") & (scores[C.TASK] == "shape_match")]
    q1, median, q3 = np.percentile(values[C.SCORE], [25, 50, 75])
    likert = pd.read_csv(rich_out / "likert_table.csv")
    row = likert[(likert["metric"] == "Intuitive") & (likert["method"] == "point_and_go")
                 & (likert["row"] == "shape_match")].iloc[0]
    assert row["cell"] == f"{median:.1f} [{q1:.1f}, {q3:.1f}]"
    assert N.OVERALL not in set(likert["row"])  # items are tested per task only
    md = (rich_out / "likert_table.md").read_text(encoding="utf-8")
    assert "Median [IQR] over participants" in md and "Wilcoxon signed-rank per item and task" in md
    assert (rich_out / "likert_table.tex").exists()
    marked = likert[likert["marks"].fillna("") != ""]
    assert set(marked["method"]) <= {"hitl_d"}
    assert len(read_results(rich_out)["likert_table"]) == len(likert)


def test_friedman_metric_on_wine(tmp_path):
    judges = [f"J{i:02d}" for i in range(1, 13)]
    scores = pd.DataFrame([{C.PARTICIPANT: j, C.METHOD: wine, C.TASK: "tasting", C.FORM: "wine",
                            C.SCALE: "Quality", C.SCORE: WINE[wine][i]}
                           for wine in WINE for i, j in enumerate(judges)])
    trials = scores[[C.PARTICIPANT, C.METHOD, C.TASK]].assign(**{C.TRIAL: 1})
    trials.to_csv(tmp_path / "trials.csv", index=False)
    scores.to_csv(tmp_path / "scores.csv", index=False)
    wines = list(WINE)
    spec = write_spec(
        tmp_path / "spec.yaml", focal=wines[2],
        methods=[{"id": w, "label": w} for w in wines],
        baselines=[{"method": wines[0], "mark": "bold"}, {"method": wines[1], "mark": "underline"}],
        metrics=[{"name": "quality", "label": "Quality", "source": "scores", "form": "wine",
                  "scale": "Quality", "better": "higher", "test": "friedman"}],
        success=None, likert=None, figures=FIGURES_OFF)
    out = tmp_path / "out"
    assert run_cli("analyze", "--trials", tmp_path / "trials.csv", "--scores",
                   tmp_path / "scores.csv", "--spec", spec, "--out", out) == 0
    results = read_results(out)
    assert "quality" not in results["anova"] and results["tests"]["quality"] == "friedman"
    rows = {f["row"]: f for f in results["rank_tests"]["quality"]}
    assert set(rows) == {"tasting", N.OVERALL}
    for row in rows.values():  # one task: Overall is the same values
        assert row["Q"] == pytest.approx(2.0, abs=1e-9) and row["p"] == pytest.approx(0.368, abs=5e-4)
        assert row["W"] == pytest.approx(0.083, abs=5e-4)
    posthoc = results["posthoc"]["quality"]
    assert {e["test"] for e in posthoc} == {"wilcoxon"} and len(posthoc) == 4
    text = (out / "results.md").read_text(encoding="utf-8")
    assert "Friedman across methods, tasting: χ²(2) = 2.00, p = .368, W = .08 (n = 12)." in text


def test_completion_time_successful_listwise(example_export, tmp_path):
    trials = pd.read_csv(example_export / "trials.csv")
    gap = (trials[C.PARTICIPANT] == "P03") & (trials[C.METHOD] == "hitl_d") & \
        (trials[C.TASK] == "unstack")
    trials.loc[gap, C.SUCCESS] = 0
    trials.to_csv(tmp_path / "trials.csv", index=False)
    spec = write_spec(tmp_path / "spec.yaml", completion_time="successful", likert=None,
                      figures=FIGURES_OFF)
    out = tmp_path / "out"
    assert run_cli("analyze", "--trials", tmp_path / "trials.csv", "--spec", spec, "--out", out,
                   "--include-synthetic") == 0
    results = read_results(out)
    anova = results["anova"]["completion_time"]
    assert anova["n"] == 11 and "P03" not in anova["participants"]
    (drop,) = anova["dropped"]
    assert drop["participant"] == "P03" and "hitl_d × unstack" in drop["reason"]
    assert results["anova"]["resets"]["n"] == 12  # other trials metrics keep every trial
    assert results["completion_time"] == {"trials": "successful",
                                          "failed_dropped": int((trials[C.SUCCESS] == 0).sum())}
    ok = trials[trials[C.SUCCESS] == 1]
    expected = ok[(ok[C.METHOD] == "cartesian") & (ok[C.TASK] == "screwdriver")].groupby(
        C.PARTICIPANT)[C.COMPLETION_TIME_S].mean().mean()
    table = pd.DataFrame(results["table"])
    cell = table[(table["metric"] == "completion_time") & (table["method"] == "cartesian")
                 & (table["row"] == "screwdriver")].iloc[0]
    assert cell["mean"] == pytest.approx(expected)
    notes = " ".join(results["notes"])
    assert "successful trials only" in notes and "excluded listwise" in notes
    report = (out / "report.html").read_text(encoding="utf-8")
    assert "excluded listwise" in report and "P03" in report


def test_completion_time_successful_needs_the_success_column(example_export, tmp_path, capsys):
    trials = pd.read_csv(example_export / "trials.csv").drop(columns=[C.SUCCESS])
    trials.to_csv(tmp_path / "trials.csv", index=False)
    spec = write_spec(tmp_path / "spec.yaml", completion_time="successful", likert=None,
                      figures=FIGURES_OFF)
    assert run_cli("analyze", "--trials", tmp_path / "trials.csv", "--spec", spec, "--out",
                   tmp_path / "o", "--include-synthetic") == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "completion_time: successful needs the success column" in err


def test_art_anova_metric_through_analyze(example_export, tmp_path):
    metrics = [{**METRICS[0], "test": "art_anova"}]
    spec = write_spec(tmp_path / "spec.yaml", metrics=metrics, likert=None, success=None,
                      figures=FIGURES_OFF)
    out = tmp_path / "out"
    assert run_cli("analyze", "--data", example_export, "--spec", spec, "--out", out,
                   "--include-synthetic") == 0
    results = read_results(out)
    anova = results["anova"]["completion_time"]
    assert anova["test"] == "art_anova" and anova["on"] == "aligned ranks"
    assert [e["effect"] for e in anova["effects"]] == ["method", "task", "method:task"]
    assert {e["test"] for e in results["posthoc"]["completion_time"]} == {"wilcoxon"}
    text = (out / "results.md").read_text(encoding="utf-8")
    assert "Aligned rank transform ANOVA" in text
    assert "(analysed by an aligned rank transform ANOVA)" in (out / "table.md").read_text("utf-8")
    json.dumps(results, allow_nan=False)
