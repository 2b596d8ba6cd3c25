"""Descriptive statistics of per-participant values: the table's cells and descriptives.csv.

Quartiles are numpy's default (linear interpolation between order statistics), which is R's
``quantile(type = 7)``; SD has ddof 1; SE = SD / sqrt(n).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from hitl_study import constants as C
from hitl_study.analysis import names as N
from hitl_study.analysis.cells import row_values

STATISTICS = N.DESCRIPTIVE_COLUMNS[3:]  # n, mean, sd, se, median, q1, q3, min, max


def describe(values: pd.Series) -> dict:
    """n, mean, SD, SE, median, quartiles, min and max of per-participant values (NaN dropped).

    Returns
    -------
    dict
        Keys ``n, mean, sd, se, median, q1, q3, min, max``; NaN where undefined (no values; SD and
        SE need 2).
    """
    x = pd.Series(values, dtype=float).dropna().to_numpy()
    n = int(x.size)
    if n == 0:
        return {"n": 0, **{k: math.nan for k in STATISTICS[1:]}}
    sd = float(x.std(ddof=1)) if n > 1 else math.nan
    q1, median, q3 = (float(q) for q in np.quantile(x, [0.25, 0.5, 0.75]))
    return {"n": n, "mean": float(x.mean()), "sd": sd, "se": sd / math.sqrt(n) if n > 1 else math.nan,
            "median": median, "q1": q1, "q3": q3, "min": float(x.min()), "max": float(x.max())}


def descriptives(cells: dict[str, pd.DataFrame], methods: list[str],
                 tasks: dict[str, list[str]]) -> pd.DataFrame:
    """One row per metric x method x task (and Overall) of per-participant values.

    Parameters
    ----------
    cells : dict
        Metric name -> cell means (``participant, method, task, value``).
    methods : list of str
        Method order.
    tasks : dict
        Metric name -> its tasks in order (Overall is appended: a participant's mean over these
        tasks, only with every task, as in the results table).

    Returns
    -------
    pandas.DataFrame
        Columns ``names.DESCRIPTIVE_COLUMNS``: ``metric, method, task, n, mean, sd, se, median,
        q1, q3, min, max``.
    """
    rows = []
    for name, frame in cells.items():
        for method in [m for m in methods if m in set(frame[C.METHOD])]:
            for task in [*tasks[name], N.OVERALL]:
                values = row_values(frame, method, task, tasks[name])
                rows.append({"metric": name, "method": method, "task": task, **describe(values)})
    return pd.DataFrame(rows, columns=list(N.DESCRIPTIVE_COLUMNS))
