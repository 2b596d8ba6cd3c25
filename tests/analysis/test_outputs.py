"""The example study through ``hitl-study analyze``: every output, checked against direct computation."""

from __future__ import annotations

import json
import re

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from hitl_study import constants as C
from tests.analysis.conftest import read_results

ANOVA_KEYS = {"effect", "F", "df1", "df2", "p", "eps", "p_gg", "df1_gg", "df2_gg", "np2", "ng2"}


def test_results_json_keys(example_out):
    results = read_results(example_out)
    assert set(results["anova"]) == {"completion_time", "nasa_tlx", "resets", "mode_switches"}
    for anova in results["anova"].values():
        assert anova["n"] == 12 and anova["dropped"] == []
        assert anova["factors"] == {"method": ["cartesian", "point_and_go", "hitl_d"],
                                    "task": ["unstack", "screwdriver", "shape_match"]}
        assert [e["effect"] for e in anova["effects"]] == ["method", "task", "method:task"]
        for effect in anova["effects"]:
            assert ANOVA_KEYS <= set(effect)
            assert effect["df1_gg"] == pytest.approx(effect["df1"] * effect["eps"])
            assert 0 < effect["eps"] <= 1
            assert effect["p_gg"] == pytest.approx(
                stats.f.sf(effect["F"], effect["df1_gg"], effect["df2_gg"]))
    assert {"Q", "df", "p"} <= set(results["cochran"][0])
    assert {"W", "p", "rbc", "method", "zero_method", "correction"} <= set(results["wilcoxon"][0])
    assert len(results["friedman"]) == 7 * 3 and len(results["wilcoxon"]) == 7 * 3 * 2
    assert results["dropped"] == [] and results["skipped"] == []
    assert results["provenance"]["protocol_hash"] == "example-seed-0"
    assert results["provenance"]["versions"]["pingouin"] == "0.7.0"


def test_anova_matches_pingouin_on_our_cell_means(example_out, example_tables):
    import pingouin as pg

    trials = example_tables["trials"]
    cells = trials.groupby([C.PARTICIPANT, C.METHOD, C.TASK])[C.COMPLETION_TIME_S].mean().reset_index()
    ref = pg.rm_anova(cells, dv=C.COMPLETION_TIME_S, within=[C.METHOD, C.TASK], subject=C.PARTICIPANT,
                      effsize="np2")
    ours = read_results(example_out)["anova"]["completion_time"]["effects"]
    assert [e["F"] for e in ours] == pytest.approx(ref["F"].tolist())
    assert [e["p_gg"] for e in ours] == pytest.approx(ref["p_GG_corr"].tolist())


def test_table_cells_and_marks(example_out, example_tables):
    table = pd.read_csv(example_out / "table.csv", keep_default_na=False)
    trials = example_tables["trials"]
    cell = trials[(trials[C.METHOD] == "cartesian") & (trials[C.TASK] == "unstack")]
    per_participant = cell.groupby(C.PARTICIPANT)[C.COMPLETION_TIME_S].mean()
    row = table[(table["row"] == "unstack") & (table["metric"] == "completion_time")
                & (table["method"] == "cartesian")].iloc[0]
    assert row["mean"] == pytest.approx(per_participant.mean())
    assert row["se"] == pytest.approx(per_participant.std(ddof=1) / np.sqrt(12))
    assert row["cell"] == f"{per_participant.mean():.1f} ± {per_participant.std(ddof=1) / np.sqrt(12):.1f}"
    # success rate overall: mean over participants of their mean task success (%)
    succ = trials[trials[C.METHOD] == "hitl_d"].groupby([C.PARTICIPANT, C.TASK])[C.SUCCESS].mean()
    overall = table[(table["row"] == "Overall") & (table["metric"] == "success")
                    & (table["method"] == "hitl_d")].iloc[0]
    assert overall["mean"] == pytest.approx(100 * succ.groupby(level=0).mean().mean())
    assert set(table["row"]) == {"unstack", "screwdriver", "shape_match", "Overall"}
    # marks only on the focal method, each from its own post-hoc test
    assert set(table.loc[table["method"] != "hitl_d", "marks"]) == {""}
    posthoc = read_results(example_out)["posthoc"]["resets"]
    for entry in posthoc:
        mark = {"point_and_go": "bold", "cartesian": "underline"}[entry["baseline"]]
        marks = table[(table["row"] == entry["row"]) & (table["metric"] == "resets")
                      & (table["method"] == "hitl_d")].iloc[0]["marks"]
        assert (mark in marks.split(";")) == entry["significant"]
    md = (example_out / "table.md").read_text(encoding="utf-8")
    tex = (example_out / "table.tex").read_text(encoding="utf-8")
    assert "Bold: HITL-D significantly better than Point-and-Go" in md
    assert "underline: HITL-D significantly better than Cartesian" in md
    assert r"\toprule" in tex and r"\midrule" in tex and r"\bottomrule" in tex
    assert r"\multicolumn{3}{c}{Success rate (\%)}" in tex and r"$\pm$" in tex
    banner, body = md.split("\n\n", 1)  # the example study is synthetic: the banner heads it
    assert banner.startswith("> **SYNTHETIC DATA: 12 of 12 participants are synthetic")
    assert body.startswith("| Task |") and body.count("\n| ") == 4  # 3 tasks + Overall


def test_posthoc_pairs_by_participant(example_out, example_tables):
    trials = example_tables["trials"]
    sub = trials[trials[C.TASK] == "screwdriver"]
    means = sub.groupby([C.METHOD, C.PARTICIPANT])[C.COMPLETION_TIME_S].mean()
    ref = stats.ttest_rel(means["hitl_d"], means["cartesian"].loc[means["hitl_d"].index])
    entry = next(e for e in read_results(example_out)["posthoc"]["completion_time"]
                 if e["row"] == "screwdriver" and e["baseline"] == "cartesian")
    assert entry["t"] == pytest.approx(ref.statistic) and entry["p"] == pytest.approx(ref.pvalue)
    assert entry["p_adj"] >= entry["p"] and entry["correction"] == "holm"


def test_wilcoxon_uses_recorded_options(example_out, example_tables):
    scores = example_tables["scores"]
    likert = scores[(scores[C.FORM] == "likert_teleop") & (scores[C.SCALE] == "Intuitive")
                    & (scores[C.TASK] == "unstack")].pivot(index=C.PARTICIPANT, columns=C.METHOD,
                                                            values=C.SCORE)
    entry = next(e for e in read_results(example_out)["wilcoxon"]
                 if e["item"] == "Intuitive" and e["row"] == "unstack" and e["baseline"] == "cartesian")
    assert (entry["method"], entry["zero_method"], entry["correction"]) == ("asymptotic", "wilcox", True)
    ref = stats.wilcoxon(likert["hitl_d"], likert["cartesian"], method="asymptotic",
                         zero_method="wilcox", correction=True)
    assert entry["W"] == pytest.approx(ref.statistic) and entry["p"] == pytest.approx(ref.pvalue)


def test_figures_each_with_csv(example_out, example_tables):
    figures = example_out / "figures"
    for stem in ("completion_time_box", "nasa_tlx_box", "mode_switches_bars", "likert_radar"):
        for ext in ("png", "svg", "pdf", "csv", "json"):
            assert (figures / f"{stem}.{ext}").stat().st_size > 0, stem
    box = pd.read_csv(figures / "completion_time_box.csv")
    assert len(box) == 12 * 3 * 3 and list(box.columns) == [
        "task", "method", "participant", "value", "n_trials", "n_timeouts", "timed_out"]
    assert list(pd.read_csv(figures / "nasa_tlx_box.csv").columns) == [
        "task", "method", "participant", "value"]  # not a time: no timeouts to flag
    bars = pd.read_csv(figures / "mode_switches_bars.csv")
    assert set(bars["error"]) == {"sd"} and len(bars) == 9  # the shipped spec: SD, as the thesis
    assert (bars["error_high"] - bars["mean"]).to_numpy() == pytest.approx(bars["sd"].to_numpy())
    trials = example_tables["trials"]
    cart = trials[(trials[C.METHOD] == "cartesian") & (trials[C.TASK] == "unstack")]
    assert bars.query("method == 'cartesian' and task == 'unstack'")["mean"].iloc[0] == \
        pytest.approx(cart.groupby(C.PARTICIPANT)[C.MODE_SWITCHES].mean().mean())
    markers = pd.read_csv(figures / "completion_time_box_markers.csv", keep_default_na=False)
    posthoc = {(e["row"], e["baseline"]): e for e in
               read_results(example_out)["posthoc"]["completion_time"]}
    for m in markers.itertuples():
        assert (m.marker != "") == (posthoc[(m.row, m.baseline)]["p_adj"] < 0.05)
    radar = pd.read_csv(figures / "likert_radar.csv")
    assert radar["mean"].between(1, 7).all() and len(radar) == 3 * 3 * 7


def test_report_is_self_contained(example_out):
    page = (example_out / "report.html").read_text(encoding="utf-8")
    assert page.count("<svg") == 4  # the four figures inline
    assert not re.search(r"""(src|href)=["']https?://""", page)
    assert "<link" not in page and "<script" not in page
    assert "example-seed-0" in page and "pingouin" in page and "0.7.0" in page
    assert "F(" in page and "Dropped participants" in page
    assert "<u><b>" in page or "<b><u>" in page  # a cell better than both baselines


def test_results_md_sentences(example_out):
    text = (example_out / "results.md").read_text(encoding="utf-8")
    sentences = re.findall(r"F\(\d+(?:\.\d\d)?, \d+(?:\.\d\d)?\) = \d+\.\d\d, p (?:=|<) \.\d{3}", text)
    assert len(sentences) == 4 * 3
    assert re.findall(r"\b(?:p|ηp²|ε|r) [=<>] -?0\.", text) == []  # bounded: no leading zero
    assert "p = .000" not in text and "p < .001" in text
    assert "scipy method = asymptotic, zero_method = wilcox" in text
    assert json.loads((example_out / "results.json").read_text())["alpha"] == 0.05


def test_report_shows_descriptives_assumptions_cis_and_every_figure_file(example_out):
    page = (example_out / "report.html").read_text(encoding="utf-8")
    described = pd.read_csv(example_out / "descriptives.csv")
    # one row of the Descriptives table per row of descriptives.csv, with its rounded mean
    body = page[page.index("<h2>Descriptives</h2>"):page.index("<h2>Statistical tests</h2>")]
    assert body.count("<tr>") == len(described) + 1
    first = described.iloc[0]
    assert f"<td>{first['mean']:.1f}</td>" in body and f"<td>{int(first['n'])}</td>" in body
    assert "<h2>Assumptions of the RM ANOVA</h2>" in page and "Mauchly W" in page
    assert re.search(r"ηp² = \.\d\d, 90% CI \[\.\d\d, \.\d\d\]", page)
    links = re.findall(r'<a href="(figures/[^"]+)">(PNG|SVG|PDF)</a>', page)
    stems = {href.rsplit(".", 1)[0] for href, _ in links}
    assert len(stems) == 4 and len(links) == 12  # four figures, each in three formats
    for href, fmt in links:
        assert (example_out / href).is_file() and href.endswith("." + fmt.lower())
