"""Read a study's exported tidy tables (trials, scores: CSV or parquet; provenance.json).

The analysis reads only these exports. Identifier columns are required; metric columns are optional
(what is absent is skipped, and said once, by the analysis). Every value is checked before anything
is computed (:mod:`hitl_study.analysis.checks`). Rows of synthetic (simulated) participants are
left out unless asked for.
"""

from __future__ import annotations

import csv
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from hitl_study import constants as C
from hitl_study.analysis import checks
from hitl_study.analysis import names as N
from hitl_study.analysis.checks import Origin
from hitl_study.errors import UserInputError

TRIAL_ID_COLUMNS = (C.PARTICIPANT, C.METHOD, C.TASK, C.TRIAL)
SCORE_REQUIRED_COLUMNS = (C.PARTICIPANT, C.METHOD, C.TASK, C.FORM, C.SCALE, C.SCORE)
SCORE_KEYS = (C.PARTICIPANT, C.METHOD, C.TASK, C.FORM, C.SCALE)
PARQUET_SUFFIX = ".parquet"


@dataclass
class StudyTables:
    """The exported tables of one study.

    Attributes
    ----------
    trials : pandas.DataFrame
        One row per trial (columns of ``constants.TRIAL_COLUMNS``; metric columns may be absent).
        The index is the row's position in its file (0-based), kept to name bad rows.
    scores : pandas.DataFrame or None
        One row per scale of a completed form (``constants.SCORE_COLUMNS``).
    provenance : dict
        The export's provenance.json (protocol hash, package versions) when present, else ``{}``.
    sources : dict
        Input file path -> SHA-256 of its bytes.
    notes : list of str
        What loading left out or could not check (said once in the outputs).
    origins : dict
        ``"trials"`` / ``"scores"`` -> :class:`~hitl_study.analysis.checks.Origin`.
    """

    trials: pd.DataFrame
    scores: pd.DataFrame | None = None
    provenance: dict = field(default_factory=dict)
    sources: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)
    origins: dict = field(default_factory=dict)

    def origin(self, table: str) -> Origin:
        """Where ``table`` came from (its name, for tables built in memory)."""
        return self.origins.get(table) or Origin(f"{table} table", csv=False)


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _header(path: Path) -> list[str]:
    with path.open(encoding="utf-8-sig", newline="") as handle:
        return next(csv.reader(handle), [])


def _read_csv(path: Path) -> pd.DataFrame:
    try:
        header = _header(path)
        frame = pd.read_csv(path, dtype=str, keep_default_na=False, na_values=[""],
                            skip_blank_lines=False)
    except pd.errors.EmptyDataError:
        raise UserInputError("empty file, expected a CSV header line", path=path) from None
    except (pd.errors.ParserError, UnicodeDecodeError, csv.Error) as exc:
        raise UserInputError(f"not a readable CSV file: {str(exc).splitlines()[0]}",
                             path=path) from None
    repeated = sorted({c for c in header if header.count(c) > 1})
    if repeated:
        raise UserInputError(f"column(s) {checks.shorten(', '.join(repeated))} appear more than "
                             "once in the header", path=path, line=1)
    blank = frame.isna().all(axis=1).to_numpy()
    last = len(blank) - (blank[::-1].argmin() if not blank.all() else len(blank))
    return frame.iloc[:last]  # trailing blank lines are not rows; blank lines inside are refused


def _read_parquet(path: Path) -> pd.DataFrame:
    import pyarrow

    try:
        frame = pd.read_parquet(path)
    except (OSError, ValueError, pyarrow.ArrowException) as exc:
        raise UserInputError(f"not a readable parquet file: {str(exc).splitlines()[0][:200]}",
                             path=path) from None
    # one set of checks for both formats: every cell as the text a CSV would hold
    return pd.DataFrame({c: frame[c].map(lambda v: None if _is_null(v) else str(v)).astype(object)
                         for c in frame.columns}, index=pd.RangeIndex(len(frame)))


def _is_null(value) -> bool:
    try:
        return bool(pd.isna(value))
    except (TypeError, ValueError):  # arrays and other containers are values, not nulls
        return False


def read_table(path: str | Path, required: tuple[str, ...],
               rules: dict[str, checks.Rule]) -> tuple[pd.DataFrame, Origin]:
    """Read a CSV or parquet table and check it; one-line ``UserInputError`` for anything bad.

    Parameters
    ----------
    path : str or Path
        ``*.parquet`` is read as parquet, anything else as CSV.
    required : tuple of str
        Columns that must be present, with a value in every row.
    rules : dict
        Column -> :class:`~hitl_study.analysis.checks.Rule` for the numeric columns (checked
        where present; empty cells allowed).

    Returns
    -------
    frame : pandas.DataFrame
        Identifier columns as strings, ``rules`` columns as floats.
    origin : Origin
    """
    path = Path(path)
    if not path.is_file():
        raise UserInputError("no such file" if not path.exists() else "not a file", path=path)
    parquet = path.suffix.lower() == PARQUET_SUFFIX
    frame = _read_parquet(path) if parquet else _read_csv(path)
    origin = Origin(str(path), csv=not parquet)
    checks.check_present(frame, origin, required)
    frame = checks.to_numbers(frame, origin, rules)
    if C.TRIAL in frame.columns and C.TRIAL in rules:  # "1", "1.0" and 1 are the same trial
        frame[C.TRIAL] = frame[C.TRIAL].astype(int).astype(str)
    return frame, origin


def read_trials(path: str | Path) -> tuple[pd.DataFrame, Origin]:
    """Read trials (see :func:`read_table`); each participant x method x task x trial once."""
    frame, origin = read_table(path, TRIAL_ID_COLUMNS, checks.TRIAL_RULES)
    if frame.empty:
        raise UserInputError("no trials in the file (only a header)", path=path)
    checks.check_unique(frame, origin, TRIAL_ID_COLUMNS, "trial")
    return frame, origin


def read_scores(path: str | Path) -> tuple[pd.DataFrame, Origin, list[str]]:
    """Read scores (see :func:`read_table`): unique per form scale, within the scale's range.

    Returns
    -------
    frame, origin, notes
        ``notes`` names forms whose ranges could not be checked.
    """
    frame, origin = read_table(path, SCORE_REQUIRED_COLUMNS, checks.SCORE_RULES)
    checks.check_unique(frame, origin, SCORE_KEYS, "score")
    return frame, origin, checks.check_score_ranges(frame, origin)


def read_provenance(path: str | Path) -> dict:
    """Read provenance.json; ``UserInputError`` if it is not a JSON object."""
    path = Path(path)
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise UserInputError(f"not readable JSON: {checks.shorten(str(exc), 200)}",
                             path=path) from None
    if not isinstance(document, dict):
        raise UserInputError("expected a JSON object", path=path)
    return document


def _find(data: Path, stem: str) -> Path | None:
    """``stem.csv`` or ``stem.parquet`` in an export directory (refusing both at once)."""
    found = [data / f"{stem}{suffix}" for suffix in (".csv", PARQUET_SUFFIX)
             if (data / f"{stem}{suffix}").exists()]
    if len(found) > 1:
        raise UserInputError(f"holds both {found[0].name} and {found[1].name}; give --trials "
                             "and --scores to choose", path=data)
    return found[0] if found else None


def _export_files(data: Path, scores: str | Path | None) -> tuple[Path, Path | None, dict]:
    if not data.is_dir():
        raise UserInputError("no such directory" if not data.exists() else "not a directory",
                             path=data)
    trials = _find(data, Path(N.TRIALS_CSV).stem)
    if trials is None:
        raise UserInputError(f"no {N.TRIALS_CSV} (or trials{PARQUET_SUFFIX}) in this export "
                             "directory", path=data)
    scores = scores if scores is not None else _find(data, Path(N.SCORES_CSV).stem)
    provenance = (read_provenance(data / N.PROVENANCE_JSON)
                  if (data / N.PROVENANCE_JSON).exists() else {})
    return trials, None if scores is None else Path(scores), provenance


def load_tables(
    data: str | Path | None = None,
    trials: str | Path | None = None,
    scores: str | Path | None = None,
    include_synthetic: bool = False,
) -> StudyTables:
    """Load an exported study: either a directory ``data`` or explicit ``trials`` / ``scores`` files.

    Parameters
    ----------
    data : str or Path, optional
        Directory with trials.csv (or trials.parquet) and optionally scores and provenance.json.
    trials, scores : str or Path, optional
        Explicit files (instead of ``data``); ``scores`` is optional.
    include_synthetic : bool
        Keep the rows whose ``synthetic`` column is 1 (simulated participants). By default they
        are left out, and a note says how many.

    Returns
    -------
    StudyTables
    """
    if (data is None) == (trials is None):
        raise UserInputError("give either a data directory (--data) or a trials file (--trials)")
    provenance: dict = {}
    if data is not None:
        trials, scores, provenance = _export_files(Path(data), scores)
    trials_frame, trials_origin = read_trials(trials)
    scores_frame, notes, origins = None, [], {"trials": trials_origin}
    if scores is not None:
        scores_frame, origins["scores"], notes = read_scores(scores)
    sources = {str(trials): _sha256(Path(trials))}
    if scores is not None:
        sources[str(scores)] = _sha256(Path(scores))
    tables = StudyTables(trials_frame, scores_frame, provenance, sources, notes, origins)
    return tables if include_synthetic else leave_out_synthetic(tables)


def synthetic_participants(tables: StudyTables) -> tuple[list[str], list[str]]:
    """Participants with real rows and with synthetic rows (``synthetic`` = 1), each sorted."""
    real, synthetic = set(), set()
    for frame in (tables.trials, tables.scores):
        if frame is None:
            continue
        flags = frame[C.SYNTHETIC] if C.SYNTHETIC in frame.columns else pd.Series(0.0, frame.index)
        synthetic |= set(frame.loc[flags == 1, C.PARTICIPANT])
        real |= set(frame.loc[flags != 1, C.PARTICIPANT])
    return sorted(real), sorted(synthetic)


def leave_out_synthetic(tables: StudyTables) -> StudyTables:
    """Drop the synthetic rows, saying so; refuse when nothing real is left."""
    if C.SYNTHETIC not in tables.trials.columns:
        tables.notes.append(f"the trials have no {C.SYNTHETIC} column: every row is taken as a "
                            "real participant")
    _, synthetic = synthetic_participants(tables)
    if not synthetic:
        return tables
    keep = {name: frame[frame[C.SYNTHETIC] != 1] if frame is not None and C.SYNTHETIC in
            frame.columns else frame
            for name, frame in (("trials", tables.trials), ("scores", tables.scores))}
    if keep["trials"].empty:
        raise UserInputError(
            f"all {len(synthetic)} participant(s) in the trials are synthetic (simulated); give "
            "--include-synthetic to analyse them (the report then says so)",
            path=tables.origin("trials").path)
    named = ", ".join(synthetic[:10]) + (", ..." if len(synthetic) > 10 else "")
    tables.notes.append(f"left out {len(synthetic)} synthetic (simulated) participant(s): {named}; "
                        "--include-synthetic analyses them")
    tables.trials, tables.scores = keep["trials"], keep["scores"]
    return tables
