"""Likert items: Friedman omnibus across methods and Wilcoxon signed-rank focal vs each baseline."""

from __future__ import annotations

import warnings

import pandas as pd
import pingouin as pg

from hitl_study import constants as C
from hitl_study.analysis import names as N
from hitl_study.analysis.anova import _num, adjust
from hitl_study.analysis.cells import complete_cases, paired
from hitl_study.analysis.effect_sizes import rank_biserial_ci
from hitl_study.analysis.spec import LikertSpec, WilcoxonSpec


def likert_cells(scores: pd.DataFrame, spec: LikertSpec) -> pd.DataFrame:
    """Item scores of the Likert form: ``participant, method, task, item, value, n_trials``.

    The scores' range was checked when they were read (:func:`checks.check_likert_range`).
    """
    rows = scores[(scores[C.FORM] == spec.form) & scores[C.SCALE].isin(spec.items)]
    rows = rows.dropna(subset=[C.SCORE])
    return (rows.rename(columns={C.SCALE: C.ITEM})
            .groupby([C.PARTICIPANT, C.METHOD, C.TASK, C.ITEM], sort=True)[C.SCORE]
            .agg(**{N.VALUE: "mean", N.N_TRIALS: "size"}).reset_index())


def friedman(cells: pd.DataFrame, item: str, task: str, methods: list[str]) -> dict:
    """Friedman test of one item in one task across methods (complete participants only).

    Returns
    -------
    dict
        ``test ("friedman"), item, row, n, Q, df, p, W (Kendall, tie-corrected), dropped``.
    """
    sub = cells[(cells[C.ITEM] == item) & (cells[C.TASK] == task)]
    complete, dropped = complete_cases(sub, methods, [task])
    result = {"test": "friedman", "item": item, "row": task, "methods": methods,
              "n": int(complete[C.PARTICIPANT].nunique()), N.DROPPED: dropped,
              "Q": None, "df": len(methods) - 1, "p": None, "W": None}
    if result["n"] >= 2 and len(methods) >= 2:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # pingouin/scipy internals (pandas deprecations, 0/0)
            res = pg.friedman(data=complete, dv=N.VALUE, within=C.METHOD, subject=C.PARTICIPANT)
        result.update(Q=_num(res["Q"].iloc[0]), df=int(res["ddof1"].iloc[0]),
                      p=_num(res["p_unc"].iloc[0]), W=_num(res["W"].iloc[0]))
    return result


def wilcoxon_posthoc(
    cells: pd.DataFrame, item: str, task: str, focal: str, baselines: list[str],
    wilcoxon: WilcoxonSpec, correction: str, alpha: float,
) -> list[dict]:
    """Wilcoxon signed-rank tests of the focal method against each baseline on one item in one task.

    Returns
    -------
    list of dict
        ``test ("wilcoxon"), item, row, focal, baseline, n, median_focal, median_baseline, W, p,
        p_adj, rbc (matched-pairs rank-biserial, positive = focal higher), rbc_ci_low,
        rbc_ci_high, ci_level (1 - alpha), method, zero_method, correction, p_correction, better,
        significant, dropped``.

    Notes
    -----
    ``W`` and ``p`` come from :func:`scipy.stats.wilcoxon` called with the spec's ``method``,
    ``zero_method`` and ``correction``, which are written into each result. ``rbc`` follows Kerby
    (2014) over the non-zero differences (pingouin ``wilcoxon``); its interval is
:func:`effect_sizes.rank_biserial_ci` over those differences (all pairs for ``zero_method``
``pratt`` and ``zsplit``, which rank the zeros too). Higher Likert scores are more
    favorable (reverse-coded items are already scored).
    """
    sub = cells[(cells[C.ITEM] == item) & (cells[C.TASK] == task)].set_index(C.PARTICIPANT)
    f_values = sub[sub[C.METHOD] == focal][N.VALUE]
    family = []
    for baseline in baselines:
        pairs, dropped = paired(f_values, sub[sub[C.METHOD] == baseline][N.VALUE], focal, baseline)
        entry = {"test": "wilcoxon", "item": item, "row": task, "focal": focal, "baseline": baseline,
                 "n": int(len(pairs)), N.DROPPED: dropped, "method": wilcoxon.method,
                 "zero_method": wilcoxon.zero_method, "correction": wilcoxon.correction,
                 "median_focal": None, "median_baseline": None, "W": None, "p": None, "rbc": None,
                 "rbc_ci_low": None, "rbc_ci_high": None, "ci_level": 1 - alpha, "note": None}
        if len(pairs):
            entry.update(median_focal=float(pairs["focal"].median()),
                         median_baseline=float(pairs["baseline"].median()))
        diffs = (pairs["focal"] - pairs["baseline"]).to_numpy()
        if len(pairs) >= 2 and (diffs != 0).any():
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = pg.wilcoxon(pairs["focal"].to_numpy(), pairs["baseline"].to_numpy(),
                                  method=wilcoxon.method, zero_method=wilcoxon.zero_method,
                                  correction=wilcoxon.correction)
            entry.update(W=_num(res["W_val"].iloc[0]), p=_num(res["p_val"].iloc[0]),
                         rbc=_num(res["RBC"].iloc[0]))
            ranked = int((diffs != 0).sum()) if wilcoxon.zero_method == "wilcox" else len(diffs)
            entry["rbc_ci_low"], entry["rbc_ci_high"] = rank_biserial_ci(entry["rbc"], ranked,
                                                                         1 - alpha)
        elif len(pairs) >= 2:
            entry["note"] = "all paired differences are zero: no test"
        family.append(entry)
    for entry, p_adj in zip(family, adjust([e["p"] for e in family], correction)):
        is_better = entry["rbc"] is not None and entry["rbc"] > 0
        entry.update(p_adj=p_adj, p_correction=correction, better=bool(is_better),
                     significant=bool(is_better and p_adj is not None and p_adj < alpha))
    return family
