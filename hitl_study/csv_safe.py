"""CSV files that are safe to open in a spreadsheet: no cell is run as a formula.

A text cell that begins with ``=``, ``+``, ``-``, ``@``, a tab or a carriage return would be read as
a formula by Excel, LibreOffice or Google Sheets (CSV injection). Such a cell gets a leading ``'``,
as OWASP advises. Numbers stay numbers: numeric columns are not touched, and neither is a text cell
that is a plain number (``-0.5`` in a column of mixed answers), which a spreadsheet reads as that
number. The rule is documented in docs/study.md.
"""

from __future__ import annotations

import os
import re
import tempfile
from pathlib import Path

import pandas as pd

FORMULA_START = ("=", "+", "-", "@", "\t", "\r")
_PLAIN_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")


def neutralise_cell(value: object) -> object:
    """``value`` with a leading ``'`` if it is text a spreadsheet would run as a formula.

    Examples
    --------
    >>> neutralise_cell("=1+1"), neutralise_cell("@SUM(A1)"), neutralise_cell("ok")
    ("'=1+1", "'@SUM(A1)", 'ok')
    >>> neutralise_cell("-0.5"), neutralise_cell(-2)
    ('-0.5', -2)
    """
    if isinstance(value, str) and value.startswith(FORMULA_START) \
            and not _PLAIN_NUMBER.fullmatch(value):
        return "'" + value
    return value


def neutralise_formulas(frame: pd.DataFrame) -> pd.DataFrame:
    """A copy of ``frame`` whose text cells are made safe (:func:`neutralise_cell`)."""
    safe = frame.copy()
    for column in safe.columns:
        if not pd.api.types.is_numeric_dtype(safe[column]):
            # element-wise, keeping the dtype: ``map`` would infer one (ints to floats)
            safe[column] = pd.Series([neutralise_cell(v) for v in safe[column]],
                                     index=safe.index, dtype=safe[column].dtype)
    return safe


def write_csv(frame: pd.DataFrame, path: str | Path) -> Path:
    """Write ``frame`` as a formula-safe CSV without the index (into an atomic directory, or
    followed by a rename: this function writes in place)."""
    path = Path(path)
    neutralise_formulas(frame).to_csv(path, index=False)
    return path


def write_csv_atomic(frame: pd.DataFrame, path: str | Path) -> Path:
    """:func:`write_csv` into a temporary sibling, then rename it over ``path``."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write_csv(frame, tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
