"""Checks of the values in exported trial and score tables, before any statistic is computed.

Every bad cell is refused as one line naming the file, the line (CSV: the file's line, the header
being line 1; parquet: the 1-based row) and the column, with the value and what was expected.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd

from hitl_study import constants as C
from hitl_study.analysis.ranges import scale_ranges
from hitl_study.errors import UserInputError

MAX_ECHO = 60  # characters of a bad value shown in an error line
MISSING_WORDS = frozenset({"nan", "none", "null", "na", "n/a", "<na>"})


def shorten(text: str, limit: int = MAX_ECHO) -> str:
    """``text`` cut to ``limit`` characters (an error line echoes little of its input)."""
    return text if len(text) <= limit else text[:limit - 3] + "..."


def clip(value: object, limit: int = MAX_ECHO) -> str:
    """A value as an error line shows it (text quoted, numbers plain), cut to ``limit`` characters."""
    if isinstance(value, (int, float, np.number)) and not isinstance(value, bool):
        return shorten(f"{float(value):g}", limit)
    return shorten(repr(value), limit)


@dataclass(frozen=True)
class Origin:
    """Where a table came from, so that a bad cell can be named.

    Attributes
    ----------
    path : str
        The file (or a table name for tables built in memory).
    csv : bool
        Rows map to file lines (row 0 is line 2); otherwise they are named ``row N`` (1-based).
    """

    path: str
    csv: bool = True

    def refuse(self, row: int, column: str, message: str) -> UserInputError:
        """A one-line error about ``column`` of data row ``row`` (0-based)."""
        if self.csv:
            return UserInputError(message, path=self.path, line=int(row) + 2, key=column)
        return UserInputError(message, path=self.path, key=f"row {int(row) + 1}, {column}")


@dataclass(frozen=True)
class Rule:
    """What a numeric column may hold: ``accepts`` maps finite-or-not floats to a boolean mask."""

    expected: str
    accepts: Callable[[np.ndarray], np.ndarray]


def _whole(v: np.ndarray) -> np.ndarray:
    return np.isfinite(v) & (v == np.floor(v))


FINITE = Rule("a finite number", np.isfinite)
BINARY = Rule("0 or 1", lambda v: (v == 0) | (v == 1))
DURATION = Rule("a finite number of seconds >= 0", lambda v: np.isfinite(v) & (v >= 0))
COUNT = Rule("a whole number >= 0", lambda v: _whole(v) & (v >= 0))
ORDINAL = Rule("a whole number >= 1", lambda v: _whole(v) & (v >= 1))

TRIAL_RULES = {
    C.TRIAL: ORDINAL, C.COMPLETION_TIME_S: DURATION, C.SUCCESS: BINARY, C.TIMED_OUT: BINARY,
    C.RESETS_REQUIRED: COUNT, C.RESETS_REQUESTED: COUNT, C.MODE_SWITCHES: COUNT,
    C.SYNTHETIC: BINARY,
}
SCORE_RULES = {C.SCORE: FINITE, C.SYNTHETIC: BINARY}
BOOLEAN_WORDS = {"true": "1", "false": "0"}  # a parquet bool column reads as True/False


def check_present(frame: pd.DataFrame, origin: Origin, required: tuple[str, ...]) -> None:
    """Every required column exists and has a value in every row."""
    missing = [c for c in required if c not in frame.columns]
    if missing:
        found = ", ".join(frame.columns)
        raise UserInputError(f"missing required column(s) {', '.join(missing)}; found "
                             f"{shorten(found, 120) if found else 'none'}", path=origin.path)
    for column in required:
        text = frame[column].astype("string").str.strip().str.lower()
        blank = (frame[column].isna() | (text == "")).fillna(True).to_numpy()
        empty = blank | text.isin(MISSING_WORDS).fillna(False).to_numpy()
        if empty.any():
            row = empty.nonzero()[0][0]
            raise origin.refuse(frame.index[row], column, "empty value in a required column"
                                if blank[row] else f"value {clip(frame[column].iloc[row])} "
                                "stands for a missing value; expected a value")


def to_numbers(frame: pd.DataFrame, origin: Origin, rules: dict[str, Rule]) -> pd.DataFrame:
    """Convert the ``rules`` columns present to floats, refusing the first bad cell.

    Empty cells stay NaN (a metric the store did not record); text, ``nan``, ``inf`` and values
    the rule does not accept are refused.
    """
    frame = frame.copy()
    for column, rule in rules.items():
        if column not in frame.columns:
            continue
        raw = frame[column]
        text = raw.astype("string").str.strip()
        text = text.str.lower().map(BOOLEAN_WORDS).fillna(text) if column == C.SYNTHETIC else text
        values = pd.to_numeric(text, errors="coerce").astype(float)
        given = raw.notna().to_numpy()
        array = values.to_numpy()
        bad = given & ~rule.accepts(array)  # NaN here is text that is not a number
        if bad.any():
            row = bad.nonzero()[0][0]
            raise origin.refuse(frame.index[row], column,
                                f"value {clip(raw.iloc[row])}, expected {rule.expected}")
        frame[column] = array
    return frame


def check_unique(frame: pd.DataFrame, origin: Origin, keys: tuple[str, ...], what: str) -> None:
    """Each combination of ``keys`` appears once; the second occurrence is named."""
    duplicated = frame.duplicated(list(keys), keep="first")
    if duplicated.any():
        row = duplicated.to_numpy().nonzero()[0][0]
        first = frame.index[(frame[list(keys)] == frame[list(keys)].iloc[row]).all(axis=1)][0]
        key = ", ".join(f"{c}={shorten(str(frame[c].iloc[row]), 24)}" for c in keys)
        where = f"line {first + 2}" if origin.csv else f"row {first + 1}"
        raise origin.refuse(frame.index[row], keys[-1],
                            f"duplicate {what} ({key}), first at {where}; each must appear once")


def check_score_ranges(scores: pd.DataFrame, origin: Origin) -> list[str]:
    """Each score lies within its scale's range as its form defines it.

    Returns
    -------
    list of str
        Notes about forms that are not registered (their scores are not range-checked).

    Raises
    ------
    UserInputError
        A scale its form does not score, or a score outside the scale's range.
    """
    notes = []
    for form, rows in scores.groupby(C.FORM, sort=True):
        ranges = scale_ranges(str(form))
        if ranges is None:
            notes.append(f"scores of form {clip(form)}: no such form is registered, so their range "
                         "is not checked")
            continue
        for index, scale, score in zip(rows.index, rows[C.SCALE], rows[C.SCORE]):
            if scale not in ranges:
                known = ", ".join(sorted(ranges))
                raise origin.refuse(index, C.SCALE, f"value {clip(scale)}, expected a scale of "
                                    f"form {shorten(str(form), 40)} ({shorten(known, 120)})")
            low, high = ranges[scale]
            if not low <= score <= high:
                raise origin.refuse(index, C.SCORE, f"value {score:g}, expected {low:g}..{high:g} "
                                    f"({form}/{scale})")
    return notes


def check_likert_range(scores: pd.DataFrame, origin: Origin, form: str, items: tuple[str, ...],
                       low: float, high: float) -> None:
    """The spec's Likert items lie within the spec's ``min..max`` (forms not registered, too)."""
    rows = scores[(scores[C.FORM] == form) & scores[C.SCALE].isin(items)].dropna(subset=[C.SCORE])
    outside = rows[(rows[C.SCORE] < low) | (rows[C.SCORE] > high)]
    if not outside.empty:
        bad = outside.iloc[0]
        raise origin.refuse(outside.index[0], C.SCORE,
                            f"value {bad[C.SCORE]:g}, expected {low:g}..{high:g} (the spec's "
                            f"likert min..max for {form}/{bad[C.SCALE]})")
