"""Two-way repeated-measures ANOVA (method x task) and paired post-hoc t tests, focal vs baselines."""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pingouin as pg
from scipy import stats

from hitl_study import constants as C
from hitl_study.analysis import names as N
from hitl_study.analysis.cells import complete_cases, paired, row_values
from hitl_study.analysis.effect_sizes import hedges_g_ci, np2_ci


def _num(value) -> float | None:
    """JSON-friendly float (None for NaN/None)."""
    if value is None:
        return None
    value = float(value)
    return None if not np.isfinite(value) else value


def adjust(pvalues: list[float | None], method: str) -> list[float | None]:
    """Adjust a family of p-values (``holm``, ``bonferroni`` or ``none``); missing ones stay None.

    References
    ----------
    Holm, S. (1979). A simple sequentially rejective multiple test procedure. Scand. J. Stat. 6, 65-70.
    """
    finite = [i for i, p in enumerate(pvalues) if p is not None and np.isfinite(p)]
    out: list[float | None] = [None] * len(pvalues)
    if not finite:
        return out
    raw = [pvalues[i] for i in finite]
    adjusted = raw if method == "none" else list(
        pg.multicomp(raw, method="bonf" if method == "bonferroni" else method)[1])
    for i, p in zip(finite, adjusted):
        out[i] = float(p)
    return out


def _effect_name(source: str) -> str:
    return source.replace(" * ", ":")


def rm_anova(cells: pd.DataFrame, metric: str, methods: list[str], tasks: list[str],
             alpha: float = 0.05) -> dict:
    """Repeated-measures ANOVA of per-participant cell means, method x task (one-way if one task).

    Parameters
    ----------
    cells : pandas.DataFrame
        ``participant, method, task, value`` (one row per cell, see :func:`cells.metric_cells`).
    metric : str
        Name recorded in the result.
    methods, tasks : list of str
        Factor levels; participants lacking any method x task cell are dropped (and listed).

    Returns
    -------
    dict
        ``metric, test ("rm_anova"), factors {method: [...], task: [...]}, n, participants, dropped,
        effects``; each effect has ``effect`` (``method``, ``task``, ``method:task``), ``F, df1,
        df2, p, eps, p_gg, df1_gg, df2_gg, np2, np2_ci_low, np2_ci_high, np2_ci_level, ng2,
        mauchly_W, mauchly_p, sphericity``.

    Notes
    -----
    pingouin 0.7.0 ``rm_anova`` with ``correction=True`` gives the Greenhouse-Geisser epsilon and
    corrected p and Mauchly's test; the corrected degrees of freedom are eps x df. Partial and
    generalized eta squared come from two calls (``effsize='np2'`` and ``'ng2'``). The interval of
    partial eta squared is :func:`effect_sizes.np2_ci` on the uncorrected F and df, at
    ``np2_ci_level`` (1 - 2 alpha).

    References
    ----------
    Bakeman, R. (2005). Recommended effect size statistics for repeated measures designs.
    Behavior Research Methods, 37(3), 379-384.
    """
    complete, dropped = complete_cases(cells, methods, tasks)
    within = [C.METHOD, C.TASK] if len(tasks) > 1 else C.METHOD
    result = {"metric": metric, "test": "rm_anova",
              "factors": {C.METHOD: methods, C.TASK: tasks},
              "n": int(complete[C.PARTICIPANT].nunique()),
              "participants": sorted(complete[C.PARTICIPANT].unique().tolist()),
              N.DROPPED: dropped, "effects": []}
    if result["n"] < 2 or len(methods) < 2:
        result["error"] = "needs at least 2 complete participants and 2 methods"
        return result
    tables = _pingouin_tables(complete, within)
    if tables is None:
        result["error"] = _not_computable(result["n"], methods, tasks)
        return result
    result["effects"].extend(_effects(tables["np2"], tables["ng2"]))
    for effect in result["effects"]:
        low, high = np2_ci(effect["F"], effect["df1"], effect["df2"], 1 - 2 * alpha)
        effect.update(np2_ci_low=low, np2_ci_high=high, np2_ci_level=1 - 2 * alpha)
    return result


def _pingouin_tables(complete: pd.DataFrame, within: list[str] | str) -> dict | None:
    """pingouin's detailed ANOVA tables with ``np2`` and with ``ng2``; None if not computable."""
    tables = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pingouin/scipy internals (pandas deprecations, 0/0)
        try:
            for effsize in ("np2", "ng2"):
                tables[effsize] = pg.rm_anova(data=complete, dv=N.VALUE, within=within,
                                              subject=C.PARTICIPANT, detailed=True,
                                              correction=True, effsize=effsize)
        except (ZeroDivisionError, ValueError, np.linalg.LinAlgError):
            # e.g. Mauchly's test with too few participants for the number of cells
            return None
    return tables


def _not_computable(n: int, methods: list[str], tasks: list[str]) -> str:
    """Why the ANOVA failed, in words: the exception's own text is not for a paper."""
    cells_per = len(methods) * max(len(tasks), 1)
    return (f"not computable with n = {n} participants for "
            f"{cells_per} cells (the sphericity test and corrections need "
            "more participants, or the values do not vary)")


def _effects(np2: pd.DataFrame, ng2: pd.DataFrame) -> list[dict]:
    """One entry per effect row of the tables (the Error row only lends its df)."""
    error_df = None
    if "DF" in np2.columns:  # one-way layout: an Error row carries the denominator df
        error_df = float(np2.loc[np2["Source"] == "Error", "DF"].iloc[0])
    effects = []
    for i, row in np2.iterrows():
        if row["Source"] == "Error":
            continue
        df1 = float(row["ddof1"] if "ddof1" in np2.columns else row["DF"])
        df2 = float(row["ddof2"]) if error_df is None else error_df
        effects.append(_effect(row, ng2.loc[i], df1, df2))
    return effects


def _effect(row: pd.Series, ng2_row: pd.Series, df1: float, df2: float) -> dict:
    """One effect's statistics, with None where pingouin's value is undefined."""
    eps = _num(row.get("eps"))  # None when undefined (zero variance)
    eps = None if eps is None else min(eps, 1.0)
    f_value = _num(row.get("F"))
    # F is infinite or undefined when the error term has no variance: then no p either
    p_unc = None if f_value is None else _num(row.get("p_unc"))
    p_gg = None if f_value is None else _num(row.get("p_GG_corr"))
    return {
        N.EFFECT: _effect_name(row["Source"]),
        "F": f_value, "df1": df1, "df2": df2, "p": p_unc,
        "eps": eps, "p_gg": p_unc if p_gg is None else p_gg,
        "df1_gg": None if eps is None else df1 * eps,
        "df2_gg": None if eps is None else df2 * eps,
        "np2": _num(row.get("np2")), "ng2": _num(ng2_row.get("ng2")),
        "mauchly_W": _num(row.get("W_spher")), "mauchly_p": _num(row.get("p_spher")),
        "sphericity": None if pd.isna(row.get("sphericity")) else bool(row.get("sphericity")),
    }


NO_PAIRS = "fewer than 2 participants with both values"
NO_VARIANCE = "the paired differences have zero variance"


def _paired_t(pairs: pd.DataFrame, n: int, entry: dict, level: float) -> dict:
    """One paired t test; ``note`` says why t, p and dz are None when they are not computable."""
    entry.update({"mean_focal": None, "mean_baseline": None, "mean_diff": None, "t": None,
                  "df": None, "p": None, "dz": None, "g": None, "g_ci_low": None,
                  "g_ci_high": None, "ci_level": level, "note": None})
    if n:
        entry.update(mean_focal=float(pairs["focal"].mean()),
                     mean_baseline=float(pairs["baseline"].mean()),
                     mean_diff=float((pairs["focal"] - pairs["baseline"]).mean()))
    if n < 2:
        entry["note"] = NO_PAIRS
        return entry
    diff = (pairs["focal"] - pairs["baseline"]).to_numpy(dtype=float)
    # a constant difference has no sampling variance: t would be infinite (or 0/0) and p = 0,
    # which would read as significant; it is not a test result, so none is given
    if np.allclose(diff, diff[0], rtol=0.0, atol=1e-12 * max(1.0, float(np.abs(diff).max()))):
        entry.update(df=n - 1, note=NO_VARIANCE)
        return entry
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # scipy internals (pandas deprecations)
        res = stats.ttest_rel(pairs["focal"], pairs["baseline"])
    g, low, high = hedges_g_ci(pairs["focal"].to_numpy(), pairs["baseline"].to_numpy(), level)
    entry.update(t=_num(res.statistic), df=n - 1, p=_num(res.pvalue),
                 dz=_num(diff.mean() / diff.std(ddof=1)), g=g, g_ci_low=low, g_ci_high=high)
    return entry


def paired_posthoc(
    cells: pd.DataFrame,
    metric: str,
    focal: str,
    baselines: list[str],
    tasks: list[str],
    better: str,
    correction: str,
    alpha: float,
) -> list[dict]:
    """Paired t tests of the focal method against each baseline, within each task and overall.

    Participants are paired by id; those without both values are dropped and listed. The p-values of
    one row (task or Overall) across the baselines form one family for ``correction``.

    Returns
    -------
    list of dict
        One per row x baseline: ``metric, row, focal, baseline, n, mean_focal, mean_baseline,
        mean_diff, t, df, p, p_adj, correction, dz, g, g_ci_low, g_ci_high, ci_level, better,
        significant, dropped, note`` (``note``: why t, p and dz are None, e.g. zero variance of
        the differences; ``g``: paired Hedges g with its 1 - alpha interval, see
        :func:`effect_sizes.hedges_g_ci`). ``better``
        is direction aware (lower or higher is better per ``better``); ``significant`` means
        ``p_adj < alpha`` *and* better.
    """
    out = []
    for row in [*tasks, N.OVERALL]:
        family = []
        f_values = row_values(cells, focal, row, tasks)
        for baseline in baselines:
            pairs, dropped = paired(f_values, row_values(cells, baseline, row, tasks), focal, baseline)
            n = len(pairs)
            family.append(_paired_t(pairs, n, {
                "metric": metric, "test": "paired_t", "row": row, "focal": focal,
                "baseline": baseline, "n": n, N.DROPPED: dropped}, 1 - alpha))
        for entry, p_adj in zip(family, adjust([e["p"] for e in family], correction)):
            diff = entry["mean_diff"]
            is_better = diff is not None and (diff < 0 if better == "lower" else diff > 0)
            entry.update(p_adj=p_adj, correction=correction, better=bool(is_better),
                         significant=bool(is_better and p_adj is not None and p_adj < alpha))
            out.append(entry)
    return out
