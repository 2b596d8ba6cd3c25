"""Published reference data pushed through our own analyze path (CSV files -> CLI -> results.json).

Reference values: pingouin's datasets and their documented results (docs/analysis.md), which
pingouin validates against real-statistics.com (rm_anova2, cochran) and R's friedman.test (wine).
"""

from __future__ import annotations

import pandas as pd
import pingouin as pg
import pytest

from hitl_study import constants as C
from tests.analysis.conftest import read_results, run_cli, write_spec

FIGURES_OFF = {"boxplots": [], "bars": None, "radar": False}


def test_rm_anova2_through_analyze(tmp_path):
    df = pg.read_dataset("rm_anova2")  # 10 subjects, Time (2) x Metric (3), one value per cell
    trials = pd.DataFrame({
        C.PARTICIPANT: [f"S{s:02d}" for s in df["Subject"]], C.METHOD: df["Metric"].str.lower(),
        C.TASK: df["Time"].str.lower(), C.TRIAL: 1, C.COMPLETION_TIME_S: df["Performance"]})
    trials.to_csv(tmp_path / "trials.csv", index=False)
    spec = write_spec(
        tmp_path / "spec.yaml", title="rm_anova2", focal="action",
        methods=[{"id": "product", "label": "Product"}, {"id": "client", "label": "Client"},
                 {"id": "action", "label": "Action"}],
        tasks=[{"id": "pre", "label": "Pre"}, {"id": "post", "label": "Post"}],
        baselines=[{"method": "product", "mark": "bold"}, {"method": "client", "mark": "underline"}],
        metrics=[{"name": "completion_time", "label": "Performance", "source": "trials",
                  "columns": [C.COMPLETION_TIME_S], "better": "higher"}],
        success=None, likert=None, figures={"boxplots": ["completion_time"], "bars": None,
                                            "radar": False})
    out = tmp_path / "out"
    assert run_cli("analyze", "--trials", tmp_path / "trials.csv", "--spec", spec, "--out", out) == 0
    anova = read_results(out)["anova"]["completion_time"]
    assert anova["n"] == 10 and anova["dropped"] == []
    effects = {e["effect"]: e for e in anova["effects"]}
    assert set(effects) == {"method", "task", "method:task"}
    assert effects["task"]["F"] == pytest.approx(33.852, abs=1e-3)
    assert effects["method"]["F"] == pytest.approx(26.959, abs=1e-3)
    inter = effects["method:task"]
    assert inter["F"] == pytest.approx(12.632, abs=1e-3)
    assert inter["eps"] == pytest.approx(0.727, abs=1e-3)
    assert inter["p_gg"] == pytest.approx(0.00171, abs=1e-5)
    assert (inter["df1"], inter["df2"]) == (2, 18)
    assert inter["df1_gg"] == pytest.approx(2 * 0.727166, abs=1e-4)
    assert inter["df2_gg"] == pytest.approx(18 * 0.727166, abs=1e-3)
    assert [effects[k]["np2"] for k in ("task", "method", "method:task")] == pytest.approx(
        [0.790, 0.750, 0.584], abs=1e-3)
    assert effects["task"]["ng2"] == pytest.approx(0.254, abs=1e-3)
    assert effects["task"]["eps"] == 1.0 and effects["task"]["p_gg"] == effects["task"]["p"]
    text = (out / "results.md").read_text(encoding="utf-8")
    # the 90 % interval of partial eta squared follows it (effect_sizes.np2_ci, tested against
    # apaTables/MBESS in test_effect_sizes.py), on the uncorrected F and df
    assert ("Interaction method × task: F(1.45, 13.09) = 12.63, p = .002, ηp² = .58, "
            "90% CI [.26, .70], ε = .73") in text
    assert "Main effect of task: F(1, 9) = 33.85, p < .001, ηp² = .79, 90% CI [.44, .87] (n = 10)" \
        in text
    assert ("Main effect of method: F(1.94, 17.44) = 26.96, p < .001, ηp² = .75, 90% CI [.50, .82], "
            "ε = .97") in text
    assert (out / "figures" / "completion_time_box.csv").exists()
    assert "Mean ± SE" in (out / "table.md").read_text(encoding="utf-8")


def test_cochran_through_analyze(tmp_path):
    df = pg.read_dataset("cochran")  # 20 subjects, Energetic (0/1) on Monday/Wednesday/Friday
    trials = pd.DataFrame({C.PARTICIPANT: df["Subject"].astype(str), C.METHOD: df["Time"].str.lower(),
                           C.TASK: "energy", C.TRIAL: 1, C.SUCCESS: df["Energetic"]})
    trials.to_csv(tmp_path / "trials.csv", index=False)
    spec = write_spec(
        tmp_path / "spec.yaml", focal="friday",
        methods=[{"id": "monday", "label": "Mon"}, {"id": "wednesday", "label": "Wed"},
                 {"id": "friday", "label": "Fri"}],
        baselines=[{"method": "monday", "mark": "bold"}, {"method": "wednesday", "mark": "underline"}],
        likert=None)
    out = tmp_path / "out"
    assert run_cli("analyze", "--trials", tmp_path / "trials.csv", "--spec", spec, "--out", out) == 0
    results = read_results(out)
    (entry,) = results["cochran"]  # per task; Overall is a test on per-participant rates
    assert entry["row"] == "energy"
    assert entry["Q"] == pytest.approx(6.706, abs=1e-3)
    assert entry["p"] == pytest.approx(0.035, abs=5e-4)
    assert entry["df"] == 2 and entry["n_blocks"] == 20
    # one trial per participant: the per-participant rates are 0/100 %, and Friedman on them
    # equals Cochran's Q on the same blocks (Cochran 1950; R friedman.test gives the same)
    overall = results["success_overall"]["friedman"]
    assert overall["row"] == "Overall" and overall["n"] == 20
    assert overall["Q"] == pytest.approx(6.706, abs=1e-3)
    # default metrics whose columns are absent are skipped and said once
    assert any("Completion time (s): skipped" in s for s in results["skipped"])
    assert "Q(2) = 6.71, p = .035" in (out / "results.md").read_text(encoding="utf-8")
    # exact McNemar against the binomial test on the discordant pairs
    from scipy.stats import binomtest

    for e in (e for e in results["mcnemar"] if e["row"] == "energy"):
        assert e["p"] == pytest.approx(binomtest(e["b"], e["b"] + e["c"]).pvalue, abs=1e-12)


WINE = {  # pingouin.friedman docstring data (12 judges rate three wines); R friedman.test: Q = 2
    "white": [10, 8, 7, 9, 7, 4, 5, 6, 5, 10, 4, 7],
    "red": [7, 5, 8, 6, 5, 7, 9, 6, 4, 6, 7, 3],
    "rose": [8, 5, 6, 4, 7, 5, 3, 7, 6, 4, 4, 3],
}


def test_friedman_wine_through_analyze(tmp_path):
    judges = [f"J{i + 1:02d}" for i in range(12)]
    scores = pd.DataFrame([{C.PARTICIPANT: j, C.METHOD: wine, C.TASK: "tasting", C.FORM: "wine",
                            C.SCALE: "Quality", C.SCORE: WINE[wine][i]}
                           for wine in WINE for i, j in enumerate(judges)])
    trials = scores[[C.PARTICIPANT, C.METHOD, C.TASK]].assign(**{C.TRIAL: 1})
    scores.to_csv(tmp_path / "scores.csv", index=False)
    trials.to_csv(tmp_path / "trials.csv", index=False)
    spec = write_spec(
        tmp_path / "spec.yaml", focal="white",
        methods=[{"id": w, "label": w.title()} for w in WINE],
        baselines=[{"method": "red", "mark": "bold"}, {"method": "rose", "mark": "underline"}],
        likert={"form": "wine", "items": ["Quality"], "min": 1, "max": 10},
        wilcoxon={"method": "exact", "zero_method": "pratt", "correction": False})
    out = tmp_path / "out"
    assert run_cli("analyze", "--trials", tmp_path / "trials.csv", "--scores",
                   tmp_path / "scores.csv", "--spec", spec, "--out", out) == 0
    results = read_results(out)
    (friedman,) = results["friedman"]
    assert friedman["Q"] == pytest.approx(2.0, abs=1e-9)
    assert friedman["p"] == pytest.approx(0.368, abs=5e-4)
    assert friedman["W"] == pytest.approx(0.083, abs=5e-4)
    assert "χ²(2) = 2.00, p = .368, W = .08" in (out / "results.md").read_text(encoding="utf-8")
    # the scipy options are recorded and used
    from scipy.stats import wilcoxon

    for w in results["wilcoxon"]:
        assert (w["method"], w["zero_method"], w["correction"]) == ("exact", "pratt", False)
        ref = wilcoxon(WINE["white"], WINE[w["baseline"]], method="exact", zero_method="pratt")
        assert w["W"] == pytest.approx(ref.statistic) and w["p"] == pytest.approx(ref.pvalue)
    assert not (out / "table.md").exists()  # Likert-only data: no results table, said once
    assert any("results table: skipped" in s for s in results["skipped"])
    assert (out / "figures" / "likert_radar.csv").exists()
