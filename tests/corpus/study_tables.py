"""A small, valid exported study (trials and scores) for the analysis cases of the corpus.

Two real participants, the study's three methods, one task, one trial each: every value is within
its range, so a case changes exactly one thing and the analysis refuses that.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from hitl_study import constants as C
from hitl_study.analysis.example import make_example_study


def study_tables(synthetic: int = 0) -> dict[str, pd.DataFrame]:
    """``trials`` and ``scores`` with every cell as text (so a case can put any text in a cell)."""
    tables = make_example_study(2, seed=5, tasks=("unstack",), n_trials=1)
    out = {}
    for name in ("trials", "scores"):
        frame = tables[name].astype(object)
        frame[C.SYNTHETIC] = synthetic
        out[name] = frame.astype(str).reset_index(drop=True)
    return out


def write_export(directory: Path, tables: dict[str, pd.DataFrame] | None = None,
                 fmt: str = "csv") -> Path:
    """Write ``tables`` (default: :func:`study_tables`) as ``trials.<fmt>`` and ``scores.<fmt>``."""
    directory.mkdir(parents=True, exist_ok=True)
    tables = study_tables() if tables is None else tables
    for name, frame in tables.items():
        path = directory / f"{name}.{fmt}"
        if fmt == "csv":
            frame.to_csv(path, index=False)
        else:
            frame.to_parquet(path, index=False)
    return directory


def row_of(frame: pd.DataFrame, **where) -> int:
    """The index of the first row matching ``where`` (column -> text)."""
    mask = pd.Series(True, index=frame.index)
    for column, value in where.items():
        mask &= frame[column] == value
    return int(mask.to_numpy().nonzero()[0][0])
