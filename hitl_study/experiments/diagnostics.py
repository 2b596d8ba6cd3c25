"""Orientation diagnostics: does a policy's error against the task's plan follow the task?

Every policy query of an evaluation trial is stored with its angle to the plan's orientation
(:class:`~hitl_study.experiments.evaluation.OrientationProbe`). These functions summarize the
queries per plan phase and per share of the trial, and measure how much of the error the
phases explain. A policy that follows the task's structure is close to the plan in every phase;
one whose predictions lack structure (the thesis' reading of HITL-D) is right where its
unstructured guess happens to match the plan and wrong elsewhere, so its error rises and falls
with the phases (docs/experiments.md, "Orientation diagnostics").
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from hitl_study import constants as C

PROGRESS_BINS = 10
MEAN_ERROR_DEG = "mean_error_deg"
MEDIAN_ERROR_DEG = "median_error_deg"
PROGRESS_BIN = "progress_bin"
PHASE_ETA_SQUARED = "phase_eta_squared"
PHASES = "phases"
_KEYS = [C.TRAIN_TASK, C.METHOD]


def _located(trials: pd.DataFrame, queries: pd.DataFrame) -> pd.DataFrame:
    """Queries with a finite error, with their trial's task, method and n."""
    keep = [C.TRIAL_ID, C.TRAIN_TASK, C.METHOD, C.N_DEMOS]
    merged = queries.merge(trials[keep], on=C.TRIAL_ID, how="inner")
    return merged[np.isfinite(merged[C.ERROR_DEG].astype(float))]


def _errors(group: pd.DataFrame) -> dict:
    err = group[C.ERROR_DEG].astype(float)
    return {C.QUERIES: len(err), MEAN_ERROR_DEG: float(err.mean()),
            MEDIAN_ERROR_DEG: float(err.median())}


def error_by_phase(trials: pd.DataFrame, queries: pd.DataFrame) -> pd.DataFrame:
    """Query errors per task, method and plan phase (all demonstration counts together).

    Returns
    -------
    DataFrame
        ``train_task``, ``method``, ``phase`` (``name:object``), ``phase_index`` (the mean order
        in which the evaluator reached the phase; the rows are sorted by it), ``queries``,
        ``mean_error_deg``, ``median_error_deg``.
    """
    located = _located(trials, queries)
    located = located[located[C.PHASE_INDEX] >= 0]
    rows = [{**dict(zip([*_KEYS, C.PHASE], key)), C.PHASE_INDEX: float(g[C.PHASE_INDEX].mean()),
             **_errors(g)} for key, g in located.groupby([*_KEYS, C.PHASE], sort=True)]
    table = pd.DataFrame(rows, columns=[*_KEYS, C.PHASE, C.PHASE_INDEX, C.QUERIES, MEAN_ERROR_DEG,
                                        MEDIAN_ERROR_DEG])
    return table.sort_values([*_KEYS, C.PHASE_INDEX], kind="stable", ignore_index=True)


def error_by_progress(trials: pd.DataFrame, queries: pd.DataFrame,
                      bins: int = PROGRESS_BINS) -> pd.DataFrame:
    """Query errors per task, method and tenth of the trial (``progress`` = time / trial end).

    Returns
    -------
    DataFrame
        ``train_task``, ``method``, ``progress_bin`` (0 .. bins - 1), ``queries``,
        ``mean_error_deg``, ``median_error_deg``.
    """
    located = _located(trials, queries).copy()
    located[PROGRESS_BIN] = np.minimum((located[C.PROGRESS] * bins).astype(int), bins - 1)
    rows = [{**dict(zip([*_KEYS, PROGRESS_BIN], key)), **_errors(g)}
            for key, g in located.groupby([*_KEYS, PROGRESS_BIN], sort=True)]
    return pd.DataFrame(rows, columns=[*_KEYS, PROGRESS_BIN, C.QUERIES, MEAN_ERROR_DEG,
                                       MEDIAN_ERROR_DEG])


def phase_structure(trials: pd.DataFrame, queries: pd.DataFrame) -> pd.DataFrame:
    """How much of a method's query error the plan phases explain (eta squared).

    Returns
    -------
    DataFrame
        ``train_task``, ``method``, ``queries``, ``phases`` (phases with queries),
        ``mean_error_deg``, ``median_error_deg``, ``phase_eta_squared``.

    Notes
    -----
    ``eta^2 = SS_between / SS_total`` of the errors grouped by phase (one-way ANOVA's effect
    size; Cohen 1973). Near 0: the error is the same in every phase (small everywhere for a
    policy that follows the plan, or unrelated to it); near 1: the phase decides it. Read it
    beside the mean: a low mean error with a low eta squared is a policy that tracks the task.
    NaN with fewer than two phases or no spread.
    """
    located = _located(trials, queries)
    located = located[located[C.PHASE_INDEX] >= 0]
    rows = []
    for key, g in located.groupby(_KEYS, sort=True):
        err = g[C.ERROR_DEG].astype(float)
        total = float(((err - err.mean()) ** 2).sum())
        between = float(sum(len(p) * (p.mean() - err.mean()) ** 2
                            for _, p in err.groupby(g[C.PHASE])))
        phases = int(g[C.PHASE].nunique())
        eta = between / total if total > 0 and phases > 1 else float("nan")
        rows.append({**dict(zip(_KEYS, key)), PHASES: phases, **_errors(g), PHASE_ETA_SQUARED: eta})
    return pd.DataFrame(rows, columns=[*_KEYS, C.QUERIES, PHASES, MEAN_ERROR_DEG, MEDIAN_ERROR_DEG,
                                       PHASE_ETA_SQUARED])


def orientation_tables(trials: pd.DataFrame, queries: pd.DataFrame) -> dict[str, pd.DataFrame]:
    """``orientation_by_phase``, ``orientation_by_progress`` and ``orientation_structure``."""
    return {"orientation_by_phase": error_by_phase(trials, queries),
            "orientation_by_progress": error_by_progress(trials, queries),
            "orientation_structure": phase_structure(trials, queries)}


__all__ = ["error_by_phase", "error_by_progress", "orientation_tables", "phase_structure"]
