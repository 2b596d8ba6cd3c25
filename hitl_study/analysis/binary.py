"""Binary success: per task, Cochran's Q across methods and exact McNemar post-hoc tests (focal vs
baselines) on participant x trial blocks; overall, tests on per-participant success rates.

Trials of one participant are not independent, so the Overall row does not pool participant x task
x trial blocks: each participant's success rate over the tasks (the mean of their per-task rates,
as in the results table) is compared across methods with a Friedman test and, focal vs each
baseline, Wilcoxon signed-rank tests (docs/analysis.md, "Success").
"""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pingouin as pg
from statsmodels.stats.contingency_tables import mcnemar

from hitl_study import constants as C
from hitl_study.analysis import names as N
from hitl_study.analysis.anova import _num, adjust
from hitl_study.analysis.cells import row_values
from hitl_study.analysis.likert import friedman, wilcoxon_posthoc
from hitl_study.analysis.spec import WilcoxonSpec

BLOCK_KEYS = [C.PARTICIPANT, C.TASK, C.TRIAL]


def success_blocks(trials: pd.DataFrame, column: str, row: str, tasks: list[str]) -> pd.DataFrame:
    """Wide table of success (0/1): one row per block (participant x task x trial), one column per method.

    ``row`` is a task (``tasks`` is kept for callers of earlier versions). Missing trials are NaN.
    """
    sub = trials[trials[C.TASK] == row]
    sub = sub.dropna(subset=[column])
    return sub.pivot_table(index=BLOCK_KEYS, columns=C.METHOD, values=column, aggfunc="first")


def _block_drops(wide: pd.DataFrame, methods: list[str]) -> tuple[pd.DataFrame, list[dict]]:
    wide = wide.reindex(columns=methods)
    incomplete = wide.isna().any(axis=1)
    dropped = []
    for (participant, task, trial), values in wide[incomplete].iterrows():
        lacking = [m for m in methods if pd.isna(values[m])]
        dropped.append({C.PARTICIPANT: participant,
                        N.REASON: f"block {task} trial {trial} lacks {', '.join(lacking)}"})
    return wide[~incomplete], dropped


def cochran_q(trials: pd.DataFrame, column: str, methods: list[str], row: str, tasks: list[str]) -> dict:
    """Cochran's Q test of success across methods; blocks = participant x task x trial.

    Returns
    -------
    dict
        ``test ("cochran"), row, methods, n_blocks, n, Q, df, p, dropped`` (incomplete blocks are
        dropped and listed by participant).

    References
    ----------
    Cochran, W. G. (1950). The comparison of percentages in matched samples. Biometrika 37, 256-266.
    """
    complete, dropped = _block_drops(success_blocks(trials, column, row, tasks), methods)
    result = {"test": "cochran", "row": row, "methods": methods, "n_blocks": int(len(complete)),
              "n": int(complete.index.get_level_values(C.PARTICIPANT).nunique()),
              N.DROPPED: dropped, "Q": None, "df": len(methods) - 1, "p": None}
    if len(complete) < 2:
        return result
    long = complete.reset_index()
    long[N.BLOCK_ID] = long[BLOCK_KEYS].astype(str).agg("|".join, axis=1)
    long = long.melt(id_vars=[N.BLOCK_ID], value_vars=methods, var_name=C.METHOD, value_name=column)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pingouin/scipy internals (pandas deprecations, 0/0)
        res = pg.cochran(data=long, dv=column, within=C.METHOD, subject=N.BLOCK_ID)
    result.update(Q=_num(res["Q"].iloc[0]), df=int(res["dof"].iloc[0]), p=_num(res["p_unc"].iloc[0]))
    return result


def mcnemar_posthoc(
    trials: pd.DataFrame, column: str, focal: str, baselines: list[str], row: str,
    tasks: list[str], correction: str, alpha: float,
) -> list[dict]:
    """Exact McNemar tests of the focal method against each baseline, blocks paired by id.

    Returns
    -------
    list of dict
        ``test ("mcnemar_exact"), row, focal, baseline, n_blocks, b (focal success, baseline
        failure), c (the reverse), rate_focal, rate_baseline, p, p_adj, correction, better,
        significant, dropped``.
    """
    wide = success_blocks(trials, column, row, tasks)
    family = []
    for baseline in baselines:
        pair, dropped = _block_drops(wide, [focal, baseline]) if {focal, baseline} <= set(
            wide.columns) else (wide.iloc[0:0].reindex(columns=[focal, baseline]), [])
        f, b = pair[focal].to_numpy() > 0.5, pair[baseline].to_numpy() > 0.5
        n01, n10 = int(np.sum(f & ~b)), int(np.sum(~f & b))
        entry = {"test": "mcnemar_exact", "row": row, "focal": focal, "baseline": baseline,
                 "n_blocks": int(len(pair)), "b": n01, "c": n10, N.DROPPED: dropped,
                 "rate_focal": _num(f.mean() * 100) if len(pair) else None,
                 "rate_baseline": _num(b.mean() * 100) if len(pair) else None, "p": None}
        if len(pair):
            table = [[int(np.sum(f & b)), n01], [n10, int(np.sum(~f & ~b))]]
            entry["p"] = 1.0 if n01 + n10 == 0 else _num(mcnemar(table, exact=True).pvalue)
        family.append(entry)
    for entry, p_adj in zip(family, adjust([e["p"] for e in family], correction)):
        is_better = entry["b"] > entry["c"]
        entry.update(p_adj=p_adj, correction=correction, better=bool(is_better),
                     significant=bool(is_better and p_adj is not None and p_adj < alpha))
    return family


def success_cells(trials: pd.DataFrame, column: str) -> pd.DataFrame:
    """Per-participant success rate (%) per method x task: ``participant, method, task, value, n_trials``."""
    rows = trials.dropna(subset=[column])
    return (rows.groupby([C.PARTICIPANT, C.METHOD, C.TASK], sort=True)[column]
            .agg(**{N.VALUE: lambda s: 100.0 * float(np.mean(s > 0.5)), N.N_TRIALS: "size"})
            .reset_index())


def overall_success(
    trials: pd.DataFrame, column: str, methods: list[str], focal: str, baselines: list[str],
    tasks: list[str], wilcoxon: WilcoxonSpec, correction: str, alpha: float,
) -> dict:
    """Overall success on per-participant success rates (%): Friedman, then Wilcoxon post-hoc.

    A participant's overall rate for a method is the mean of their per-task success rates (each
    task weighs the same, only with every task), so each participant is one block.

    Returns
    -------
    dict
        ``friedman`` (see :func:`likert.friedman`, ``item`` = ``column``, ``row`` = Overall) and
        ``wilcoxon`` (list, see :func:`likert.wilcoxon_posthoc`), each marked ``on:
        "per-participant success rate (%)"``.

    References
    ----------
    Friedman, M. (1937). The use of ranks to avoid the assumption of normality implicit in the
    analysis of variance. JASA 32(200), 675-701. Hurlbert, S. H. (1984). Pseudoreplication and the
    design of ecological field experiments. Ecological Monographs 54(2), 187-211.
    """
    cells = success_cells(trials, column)
    rates = pd.concat([row_values(cells, m, N.OVERALL, tasks).rename(m) for m in methods], axis=1)
    long = (rates.rename_axis(C.PARTICIPANT).reset_index()
            .melt(id_vars=[C.PARTICIPANT], var_name=C.METHOD, value_name=N.VALUE).dropna()
            .assign(**{C.TASK: N.OVERALL, C.ITEM: column}))
    on = {"on": "per-participant success rate (%)"}
    omnibus = {**friedman(long, column, N.OVERALL, methods), **on}
    posthoc = [{**e, **on} for e in wilcoxon_posthoc(long, column, N.OVERALL, focal, baselines,
                                                      wilcoxon, correction, alpha)]
    return {"friedman": omnibus, "wilcoxon": posthoc}
