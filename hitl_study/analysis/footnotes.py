"""Text beside the tables: the assumption footnotes of the results table, the Likert table's groups.

The footnote of a metric gives Mauchly's test and the Greenhouse-Geisser epsilon per effect and
Shapiro-Wilk on the residuals, from ``results["assumptions"]``:
``Completion time (s) (RM ANOVA): Mauchly method W = .93, p = .68, ε = .94; ...; Shapiro-Wilk on
the residuals W = .98, p = .21 (n = 108).``
"""

from __future__ import annotations

import pandas as pd

from hitl_study import constants as C
from hitl_study.analysis import apa
from hitl_study.analysis.sentences import EFFECT_LABELS
from hitl_study.analysis.spec import AnalysisSpec
from hitl_study.analysis.table import TableGroup

TEST_WORDS = {"rm_anova": "RM ANOVA", "friedman": "analysed by Friedman and Wilcoxon tests",
              "art_anova": "analysed by an aligned rank transform ANOVA"}


def sphericity_text(entry: dict) -> str:
    """``method W = .93, p = .68, ε = .94``; ``task: 1 df, sphericity holds`` for two levels."""
    label = EFFECT_LABELS.get(entry["effect"], entry["effect"])
    if entry.get("df1") == 1:
        # two levels: one difference score, so sphericity cannot be violated
        return f"{label}: 1 df, sphericity holds"
    if entry.get("eps") is None:
        return f"{label}: no variance to test"
    if entry.get("mauchly_W") is None or entry.get("mauchly_p") is None:
        return f"{label}: no Mauchly test, ε = {apa.bounded(entry['eps'])}"
    return (f"{label} W = {apa.bounded(entry['mauchly_W'])}, {apa.p_value(entry['mauchly_p'])}, "
            f"ε = {apa.bounded(entry['eps'])}")


def normality_text(normality: dict) -> str:
    """``Shapiro-Wilk on the residuals W = .98, p = .21 (n = 108)``."""
    if normality.get("W") is None:
        return f"Shapiro-Wilk on the residuals: none (fewer than 3, or no variance; n = {normality['n']})"
    return (f"Shapiro-Wilk on the residuals W = {apa.bounded(normality['W'], 3)}, "
            f"{apa.p_value(normality['p'])} (n = {normality['n']})")


def assumption_footnotes(results: dict, spec: AnalysisSpec, names: list[str]) -> list[str]:
    """One footnote per table metric that has assumption checks (success has none).

    Returns
    -------
    list of str
        Starting ``Assumptions.`` (the first) and naming the test a metric was analysed with.
    """
    notes = []
    for name in names:
        checks = results["assumptions"].get(name)
        if checks is None:
            continue
        test = TEST_WORDS[results["tests"][name]]
        spher = "; ".join(sphericity_text(e) for e in checks["sphericity"]) or \
            "none (no ANOVA fitted)"
        notes.append(f"{spec.metric(name).label} ({test}): Mauchly {spher}; "
                     f"{normality_text(checks['normality'])}.")
    if notes:
        notes[0] = "Assumptions of the RM ANOVA (per-participant cell means). " + notes[0]
    return notes


def likert_groups(cells: pd.DataFrame, wilcoxon: list[dict], spec: AnalysisSpec) -> list[TableGroup]:
    """One median [IQR] column group per Likert item, marked by its Wilcoxon tests."""
    items = [i for i in spec.likert.items if i in set(cells[C.ITEM])]
    return [TableGroup(item, item, 1, cells[cells[C.ITEM] == item].drop(columns=C.ITEM),
                       [w for w in wilcoxon if w["item"] == item], "median_iqr")
            for item in items]
