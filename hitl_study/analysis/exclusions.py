"""Participants the spec excludes (``exclude:``): left out before every test, listed with reasons.

The spec names them by id with a reason (a protocol deviation, a failed attention check ...).
:func:`check_exclusions` refuses an id that is in no table, naming the spec's file, line and key;
:func:`apply_exclusions` drops their rows from trials and scores before any cell is computed.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from hitl_study import constants as C
from hitl_study.analysis import names as N
from hitl_study.analysis.io import StudyTables
from hitl_study.analysis.spec import AnalysisSpec
from hitl_study.config import line_of, read_yaml
from hitl_study.errors import UserInputError, echo


def _participants(tables: StudyTables) -> set[str]:
    found = set(tables.trials[C.PARTICIPANT])
    if tables.scores is not None:
        found |= set(tables.scores[C.PARTICIPANT])
    return found


def check_exclusions(tables: StudyTables, spec: AnalysisSpec,
                     spec_path: str | Path | None = None) -> None:
    """Refuse an excluded participant id that is in neither trials nor scores.

    Raises
    ------
    UserInputError
        Naming the spec file, the line of the entry and its key (``exclude.2.participant``).
    """
    found = _participants(tables)
    for i, entry in enumerate(spec.exclude):
        if entry.participant in found:
            continue
        loc = ("exclude", i, "participant")
        line = None if spec_path is None else line_of(read_yaml(spec_path), loc)
        known = ", ".join(sorted(found)[:8]) + (", ..." if len(found) > 8 else "")
        raise UserInputError(f"participant {echo(entry.participant)} is not in the data "
                             f"(participants: {known})", path=spec_path, line=line,
                             key=".".join(map(str, loc)))


def apply_exclusions(tables: StudyTables, spec: AnalysisSpec) -> tuple[StudyTables, list[dict]]:
    """Tables without the excluded participants' rows, and the list of exclusions.

    Returns
    -------
    tables : StudyTables
        A copy; ``tables`` itself is not changed.
    excluded : list of dict
        ``{participant, reason, in_data}`` per spec entry, in spec order (``in_data``: whether the
        participant had rows in the tables given, e.g. not when left out as synthetic).
    """
    if not spec.exclude:
        return tables, []
    found = _participants(tables)
    ids = {e.participant for e in spec.exclude}
    excluded = [{C.PARTICIPANT: e.participant, N.REASON: e.reason,
                 "in_data": e.participant in found} for e in spec.exclude]
    trials = tables.trials[~tables.trials[C.PARTICIPANT].isin(ids)]
    if trials.empty:
        raise UserInputError("exclude: every participant of the trials is excluded",
                             key="exclude")
    scores = None if tables.scores is None else tables.scores[
        ~tables.scores[C.PARTICIPANT].isin(ids)]
    return replace(tables, trials=trials, scores=scores, notes=list(tables.notes)), excluded
