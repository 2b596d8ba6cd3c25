"""Read a study's exported tidy tables (trials.csv, scores.csv, provenance.json) for the analysis.

The analysis reads only these exports. Identifier columns are required; metric columns are optional
(what is absent is skipped, and said once, by the analysis).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from hitl_study import constants as C
from hitl_study.analysis import names as N
from hitl_study.errors import UserInputError

TRIAL_ID_COLUMNS = (C.PARTICIPANT, C.METHOD, C.TASK, C.TRIAL)
SCORE_REQUIRED_COLUMNS = (C.PARTICIPANT, C.METHOD, C.TASK, C.FORM, C.SCALE, C.SCORE)
TRIAL_NUMERIC_COLUMNS = (
    C.COMPLETION_TIME_S, C.SUCCESS, C.TIMED_OUT, C.RESETS_REQUIRED, C.RESETS_REQUESTED,
    C.MODE_SWITCHES,
)


@dataclass
class StudyTables:
    """The exported tables of one study.

    Attributes
    ----------
    trials : pandas.DataFrame
        One row per trial (columns of ``constants.TRIAL_COLUMNS``; metric columns may be absent).
    scores : pandas.DataFrame or None
        One row per scale of a completed form (``constants.SCORE_COLUMNS``).
    provenance : dict
        The export's provenance.json (protocol hash, package versions) when present, else ``{}``.
    sources : dict
        Input file path -> SHA-256 of its bytes.
    """

    trials: pd.DataFrame
    scores: pd.DataFrame | None = None
    provenance: dict = field(default_factory=dict)
    sources: dict = field(default_factory=dict)


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def read_csv_checked(path: str | Path, required: tuple[str, ...], numeric: tuple[str, ...]) -> pd.DataFrame:
    """Read a CSV file; one-line ``UserInputError`` for a missing file, bad CSV or missing columns.

    Parameters
    ----------
    path : str or Path
        The CSV file.
    required : tuple of str
        Columns that must be present.
    numeric : tuple of str
        Columns that, when present, must hold numbers (empty cells allowed).

    Returns
    -------
    pandas.DataFrame
        Identifier columns as strings, ``numeric`` columns as floats.
    """
    path = Path(path)
    if not path.is_file():
        raise UserInputError("no such file" if not path.exists() else "not a file", path=path)
    try:
        frame = pd.read_csv(path, dtype=str, keep_default_na=False, na_values=[""])
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise UserInputError(f"not a readable CSV file: {str(exc).splitlines()[0]}", path=path) from None
    missing = [c for c in required if c not in frame.columns]
    if missing:
        raise UserInputError(
            f"missing required column(s) {', '.join(missing)}; found {', '.join(frame.columns) or 'none'}",
            path=path)
    for column in required:
        empty = frame[column].isna()
        if empty.any():
            line = int(empty.to_numpy().nonzero()[0][0]) + 2  # header is line 1
            raise UserInputError(f"empty value in required column {column!r}", path=path, line=line)
    for column in numeric:
        if column not in frame.columns:
            continue
        values = pd.to_numeric(frame[column], errors="coerce")
        bad = values.isna() & frame[column].notna()
        if bad.any():
            row = int(bad.to_numpy().nonzero()[0][0])
            raise UserInputError(
                f"column {column!r}: expected a number, got {frame[column].iloc[row]!r}",
                path=path, line=row + 2)
        frame[column] = values.astype(float)
    return frame


def read_trials(path: str | Path) -> pd.DataFrame:
    """Read trials.csv (see :func:`read_csv_checked`); each participant x method x task x trial once."""
    frame = read_csv_checked(path, TRIAL_ID_COLUMNS, TRIAL_NUMERIC_COLUMNS)
    if frame.empty:
        raise UserInputError("no trials in the file", path=path)
    duplicated = frame.duplicated(list(TRIAL_ID_COLUMNS), keep="first")
    if duplicated.any():
        row = int(duplicated.to_numpy().nonzero()[0][0])
        key = ", ".join(f"{c}={frame[c].iloc[row]}" for c in TRIAL_ID_COLUMNS)
        raise UserInputError(f"duplicate trial ({key}); each trial must appear once",
                             path=path, line=row + 2)
    return frame


def read_scores(path: str | Path) -> pd.DataFrame:
    """Read scores.csv (see :func:`read_csv_checked`)."""
    return read_csv_checked(path, SCORE_REQUIRED_COLUMNS, (C.SCORE,))


def read_provenance(path: str | Path) -> dict:
    """Read provenance.json; ``UserInputError`` if it is not a JSON object."""
    path = Path(path)
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise UserInputError(f"not readable JSON: {exc}", path=path) from None
    if not isinstance(document, dict):
        raise UserInputError("expected a JSON object", path=path)
    return document


def load_tables(
    data: str | Path | None = None,
    trials: str | Path | None = None,
    scores: str | Path | None = None,
) -> StudyTables:
    """Load an exported study: either a directory ``data`` or explicit ``trials`` / ``scores`` files.

    Parameters
    ----------
    data : str or Path, optional
        Directory with trials.csv and optionally scores.csv and provenance.json.
    trials, scores : str or Path, optional
        Explicit files (instead of ``data``); ``scores`` is optional.

    Returns
    -------
    StudyTables
    """
    if (data is None) == (trials is None):
        raise UserInputError("give either a data directory (--data) or a trials file (--trials)")
    provenance: dict = {}
    if data is not None:
        data = Path(data)
        if not data.is_dir():
            raise UserInputError("no such directory" if not data.exists() else "not a directory",
                                 path=data)
        trials = data / N.TRIALS_CSV
        if scores is None and (data / N.SCORES_CSV).exists():
            scores = data / N.SCORES_CSV
        if (data / N.PROVENANCE_JSON).exists():
            provenance = read_provenance(data / N.PROVENANCE_JSON)
    trials_frame = read_trials(trials)
    scores_frame = read_scores(scores) if scores is not None else None
    sources = {str(trials): _sha256(Path(trials))}
    if scores is not None:
        sources[str(scores)] = _sha256(Path(scores))
    return StudyTables(trials_frame, scores_frame, provenance, sources)
