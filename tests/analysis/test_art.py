"""The aligned rank transform against the original ARTool's output (Wobbrock et al. 2011).

Reference: ARTool (R package, mjskay/ARTool) bundles two data sets of Higgins, Blair & Tashtoush
(1990) with the aligned ranks the original ARTool produced (``Higgins1990Table1.art``,
``Higgins1990Table5.art``; copied into ``data/``), and its test suite
(tests/testthat/test.anova.art.R) gives the F values of the ANOVAs on those ranks:
Table 1 (3 x 3 between): Row 29.9925, Column 77.8668, Row:Column 0.6417;
Table 5 (split plot, Moisture between trays, Fertilizer within): Moisture 23.8326,
Fertilizer 122.4017, Moisture:Fertilizer 5.1180.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pingouin as pg
import pytest

from hitl_study import constants as C
from hitl_study.analysis import names as N
from hitl_study.analysis.anova import rm_anova
from hitl_study.analysis.art import align_and_rank, art_anova
from hitl_study.analysis.example import make_example_study
from hitl_study.analysis.cells import metric_cells
from hitl_study.analysis.spec import AnalysisSpec

DATA = Path(__file__).parent / "data"


def _read(name: str) -> pd.DataFrame:
    return pd.read_csv(DATA / name, comment="#")


def test_ranks_equal_artool_table5():
    df = _read("artool_higgins1990_table5.csv")
    ranked = align_and_rank(df, "DryMatter", ["Moisture", "Fertilizer"])
    for effect, column in (("Moisture", "art_Moisture"), ("Fertilizer", "art_Fertilizer"),
                           ("Moisture:Fertilizer", "art_Moisture_Fertilizer")):
        np.testing.assert_array_equal(ranked[effect]["rank"].to_numpy(), df[column].to_numpy())


def test_ranks_equal_artool_table1():
    df = _read("artool_higgins1990_table1.csv")
    ranked = align_and_rank(df, "Response", ["Row", "Column"])
    for effect, column in (("Row", "art_Row"), ("Column", "art_Column"),
                           ("Row:Column", "art_Row_Column")):
        np.testing.assert_array_equal(ranked[effect]["rank"].to_numpy(), df[column].to_numpy())


def test_f_values_match_artool_table5_split_plot():
    # ARTool: anova(art(DryMatter ~ Moisture*Fertilizer + Error(Tray)))
    df = _read("artool_higgins1990_table5.csv")
    ranked = align_and_rank(df, "DryMatter", ["Moisture", "Fertilizer"])
    expected = {"Moisture": 23.8326, "Fertilizer": 122.4017, "Moisture:Fertilizer": 5.1180}
    source = {"Moisture": "Moisture", "Fertilizer": "Fertilizer",
              "Moisture:Fertilizer": "Interaction"}
    for effect, f_value in expected.items():
        table = pg.mixed_anova(data=ranked[effect], dv="rank", within="Fertilizer",
                               between="Moisture", subject="Tray")
        got = float(table.loc[table["Source"] == source[effect], "F"].iloc[0])
        assert got == pytest.approx(f_value, abs=5e-4), effect


def test_f_values_match_artool_table1_between():
    # ARTool: anova(art(Response ~ Row*Column))
    df = _read("artool_higgins1990_table1.csv")
    ranked = align_and_rank(df, "Response", ["Row", "Column"])
    expected = {"Row": ("Row", 29.9925), "Column": ("Column", 77.8668),
                "Row:Column": ("Row * Column", 0.6417)}
    for effect, (source, f_value) in expected.items():
        table = pg.anova(data=ranked[effect], dv="rank", between=["Row", "Column"])
        got = float(table.loc[table["Source"] == source, "F"].iloc[0])
        assert got == pytest.approx(f_value, abs=5e-4), effect


def test_within_art_anova_uses_each_effects_own_ranks():
    t = make_example_study(8, seed=3)
    cells = metric_cells(AnalysisSpec().metric("completion_time"), t["trials"], None).cells
    methods, tasks = ["cartesian", "point_and_go", "hitl_d"], ["unstack", "screwdriver", "shape_match"]
    result = art_anova(cells, "completion_time", methods, tasks)
    assert result["test"] == "art_anova" and result["n"] == 8
    ranked = align_and_rank(cells, N.VALUE, [C.METHOD, C.TASK])
    for effect in result["effects"]:
        ranks = ranked[effect["effect"]].drop(columns=N.VALUE).rename(columns={"rank": N.VALUE})
        on_ranks = {e["effect"]: e for e in rm_anova(ranks, "x", methods, tasks)["effects"]}
        assert effect["F"] == pytest.approx(on_ranks[effect["effect"]]["F"], rel=1e-12)
        assert effect["p"] == pytest.approx(on_ranks[effect["effect"]]["p"], rel=1e-12)
        assert effect["eps"] is None and effect["p_gg"] == effect["p"]  # uncorrected, as ARTool
    # the interaction's ranks are not the main effects': aligning is per effect
    assert not np.array_equal(ranked["method"]["rank"], ranked["method:task"]["rank"])
    # ranks 1..N with ties averaged: their sum is N(N+1)/2 for every effect
    n_obs = len(cells)
    assert all(r["rank"].sum() == pytest.approx(n_obs * (n_obs + 1) / 2) for r in ranked.values())


def test_art_drops_incomplete_participants_listwise():
    t = make_example_study(6, seed=1)
    trials = t["trials"]
    trials = trials[~((trials[C.PARTICIPANT] == "P02") & (trials[C.METHOD] == "hitl_d")
                      & (trials[C.TASK] == "unstack"))]
    cells = metric_cells(AnalysisSpec().metric("completion_time"), trials, None).cells
    result = art_anova(cells, "completion_time", ["cartesian", "point_and_go", "hitl_d"],
                       ["unstack", "screwdriver", "shape_match"])
    assert result["n"] == 5 and "P02" not in result["participants"]
    assert [d["participant"] for d in result["dropped"]] == ["P02"]
