"""Per-participant cell means, computed explicitly, and complete-case selection that says who is dropped.

pingouin averages repeated rows and drops incomplete subjects silently; here trials of a
participant x method x task are averaged by us, and every test records which participants it left
out and why.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from hitl_study import constants as C
from hitl_study.analysis import names as N
from hitl_study.analysis.spec import MetricSpec

CELL_KEYS = [C.PARTICIPANT, C.METHOD, C.TASK]


@dataclass
class MetricCells:
    """Cell means of one metric.

    Attributes
    ----------
    metric : MetricSpec
    cells : pandas.DataFrame
        Columns ``participant, method, task, value, n_trials`` (one row per cell).
    columns : tuple of str
        The input columns (trials) or ``form/scale`` (scores) the values come from.
    note : str or None
        A remark about partially available input (said once in the outputs).
    """

    metric: MetricSpec
    cells: pd.DataFrame
    columns: tuple[str, ...]
    note: str | None = None


def metric_cells(
    metric: MetricSpec, trials: pd.DataFrame, scores: pd.DataFrame | None
) -> MetricCells | str:
    """Per-participant x method x task means of a metric, or a string saying why it is skipped.

    Parameters
    ----------
    metric : MetricSpec
        ``source: trials`` sums ``metric.columns`` per trial (NaN if all are empty), then averages
        the trials of a cell over the non-missing ones; ``source: scores`` averages the ``score`` of
        the ``form``/``scale`` rows of a cell.
    trials, scores : pandas.DataFrame
        Exported tables (scores may be ``None``).

    Returns
    -------
    MetricCells or str
    """
    note = None
    if metric.source == "trials":
        present = [c for c in metric.columns if c in trials.columns]
        if not present:
            return f"{metric.label}: skipped, column(s) {', '.join(metric.columns)} absent from trials"
        absent = [c for c in metric.columns if c not in present]
        if absent:
            note = f"{metric.label}: uses {', '.join(present)} only ({', '.join(absent)} absent)"
        values = trials[present].sum(axis=1, min_count=1)
        rows = trials[CELL_KEYS].assign(**{N.VALUE: values})
        columns = tuple(present)
    else:
        if scores is None:
            return f"{metric.label}: skipped, no scores table"
        rows = scores[(scores[C.FORM] == metric.form) & (scores[C.SCALE] == metric.scale)]
        if rows.empty:
            return f"{metric.label}: skipped, no {metric.form}/{metric.scale} rows in scores"
        rows = rows[CELL_KEYS].assign(**{N.VALUE: rows[C.SCORE].to_numpy()})
        columns = (f"{metric.form}/{metric.scale}",)
    rows = rows.dropna(subset=[N.VALUE])
    if rows.empty:
        return f"{metric.label}: skipped, no values"
    cells = (rows.groupby(CELL_KEYS, sort=True)[N.VALUE]
             .agg(**{N.VALUE: "mean", N.N_TRIALS: "size"}).reset_index())
    return MetricCells(metric, cells, columns, note)


def complete_cases(
    cells: pd.DataFrame, methods: list[str], tasks: list[str]
) -> tuple[pd.DataFrame, list[dict]]:
    """Keep the participants with a value in every method x task cell.

    Returns
    -------
    complete : pandas.DataFrame
        The rows of ``cells`` of complete participants, restricted to ``methods`` x ``tasks``.
    dropped : list of dict
        ``{"participant", "reason"}`` for every participant left out, naming the missing cells.
    """
    cells = cells[cells[C.METHOD].isin(methods) & cells[C.TASK].isin(tasks)]
    wanted = pd.MultiIndex.from_product([methods, tasks])
    keep, dropped = [], []
    for participant, group in cells.groupby(C.PARTICIPANT, sort=True):
        have = set(zip(group[C.METHOD], group[C.TASK]))
        missing = [f"{m} × {t}" for m, t in wanted if (m, t) not in have]
        if missing:
            dropped.append({C.PARTICIPANT: participant,
                            N.REASON: f"no data for {', '.join(missing)}"})
        else:
            keep.append(participant)
    return cells[cells[C.PARTICIPANT].isin(keep)].reset_index(drop=True), dropped


def row_values(cells: pd.DataFrame, method: str, row: str, tasks: list[str]) -> pd.Series:
    """Per-participant values of ``method`` in one table row (a task, or Overall).

    The Overall value of a participant is the mean of their task cells, defined only when they have
    every task in ``tasks`` for that method (each task weighs the same).

    Returns
    -------
    pandas.Series
        Indexed by participant.
    """
    sub = cells[cells[C.METHOD] == method]
    if row != N.OVERALL:
        return sub[sub[C.TASK] == row].set_index(C.PARTICIPANT)[N.VALUE].sort_index()
    wide = sub[sub[C.TASK].isin(tasks)].pivot(index=C.PARTICIPANT, columns=C.TASK, values=N.VALUE)
    wide = wide.reindex(columns=tasks)
    return wide.dropna().mean(axis=1).sort_index()


def paired(
    focal: pd.Series, baseline: pd.Series, focal_name: str, baseline_name: str
) -> tuple[pd.DataFrame, list[dict]]:
    """Pair two per-participant series by participant id (never by position).

    Returns
    -------
    pairs : pandas.DataFrame
        Columns ``focal``, ``baseline``, indexed by participant (inner join).
    dropped : list of dict
        ``{"participant", "reason"}`` for participants present in only one of the two.
    """
    pairs = pd.concat({"focal": focal, "baseline": baseline}, axis=1, join="inner").dropna()
    dropped = []
    for participant in sorted(set(focal.index) | set(baseline.index)):
        if participant not in pairs.index:
            lacking = focal_name if participant not in focal.index else baseline_name
            dropped.append({C.PARTICIPANT: participant, N.REASON: f"no {lacking} value to pair with"})
    return pairs, dropped


def mean_se(values: pd.Series) -> tuple[float, float, int]:
    """Mean, standard error (SD with ddof 1 over sqrt n) and n of per-participant values."""
    values = values.dropna()
    n = int(values.size)
    if n == 0:
        return float("nan"), float("nan"), 0
    se = float(values.std(ddof=1) / np.sqrt(n)) if n > 1 else float("nan")
    return float(values.mean()), se, n
