"""Export layouts besides the tidy long tables: ``wide`` (one row per participant) and ``xlsx``.

``wide``: one row per participant and one column per measure x method x task, named
``<measure>__<method>__<task>`` (two underscores between the parts, since ids hold single ones),
the layout JASP, SPSS and R's repeated-measures dialogs expect. A trials measure is the mean over
the participant's trials of that method x task (success and timed_out become proportions); a score
measure is ``<form>_<scale>`` and its value the form's score (task ``all`` for a form given per
method). A dictionary names each column's measure, method, task and source.

``xlsx``: the tidy tables as the sheets of one workbook (the ``xlsx`` extra, openpyxl), text made
safe as in the CSV files (no cell runs as a formula).
"""

from __future__ import annotations

import json

import pandas as pd

from hitl_study import constants as C
from hitl_study.csv_safe import neutralise_formulas

#: The trials columns the wide table carries (means per participant x method x task).
WIDE_TRIAL_MEASURES = (C.COMPLETION_TIME_S, C.SUCCESS, C.TIMED_OUT, C.RESETS_REQUIRED,
                       C.RESETS_REQUESTED, C.MODE_SWITCHES)
SEPARATOR = "__"
WIDE_DICTIONARY_COLUMNS = ("column", "measure", "method", "task", "source", "description")


def wide_column(measure: str, method: str, task: str) -> str:
    """The wide table's column of one measure x method x task.

    Examples
    --------
    >>> wide_column("completion_time_s", "hitl_d", "unstack")
    'completion_time_s__hitl_d__unstack'
    """
    return SEPARATOR.join((measure, method, task))


def _long_values(trials: pd.DataFrame, scores: pd.DataFrame) -> pd.DataFrame:
    """``participant, measure, method, task, value, source``: trial means and scores."""
    parts = []
    present = [c for c in WIDE_TRIAL_MEASURES if c in trials.columns]
    if len(trials):
        numeric = trials[[C.PARTICIPANT, C.METHOD, C.TASK]].assign(
            **{c: pd.to_numeric(trials[c], errors="coerce") for c in present})
        means = (numeric.groupby([C.PARTICIPANT, C.METHOD, C.TASK], sort=False)[present].mean()
                 .reset_index().melt(id_vars=[C.PARTICIPANT, C.METHOD, C.TASK],
                                     var_name="measure", value_name="value"))
        parts.append(means.assign(source="trials: mean over the trials of the block"))
    if len(scores):
        rows = scores.assign(measure=scores[C.FORM] + "_" + scores[C.SCALE],
                             value=pd.to_numeric(scores[C.SCORE], errors="coerce"))
        parts.append(rows[[C.PARTICIPANT, C.METHOD, C.TASK, "measure", "value"]]
                     .assign(source="scores: the form's score"))
    columns = [C.PARTICIPANT, "measure", C.METHOD, C.TASK, "value", "source"]
    return pd.concat(parts, ignore_index=True)[columns] if parts else pd.DataFrame(columns=columns)


def wide_table(trials: pd.DataFrame, scores: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """One row per participant, one column per measure x method x task, and its dictionary.

    Parameters
    ----------
    trials, scores : pandas.DataFrame
        The tidy tables (:func:`hitl_study.study.export.trials_table`, ``scores_table``).

    Returns
    -------
    wide : pandas.DataFrame
        ``participant, synthetic``, then one column per measure x method x task in the order
        measures, methods and tasks first appear in the data.
    dictionary : pandas.DataFrame
        ``column, measure, method, task, source, description``, one row per column of ``wide``.
    """
    long = _long_values(trials, scores)
    long["column"] = [wide_column(m, meth, t) for m, meth, t in
                      zip(long["measure"], long[C.METHOD], long[C.TASK])]
    order = list(dict.fromkeys(long.sort_values(["measure"], kind="stable")["column"]))
    wide = long.pivot_table(index=C.PARTICIPANT, columns="column", values="value",
                            aggfunc="first", sort=False).reindex(columns=order)
    people = pd.concat([trials[[C.PARTICIPANT, C.SYNTHETIC]], scores[[C.PARTICIPANT, C.SYNTHETIC]]])
    flags = people.groupby(C.PARTICIPANT, sort=True)[C.SYNTHETIC].max()
    wide = wide.reindex(flags.index)
    wide.insert(0, C.SYNTHETIC, flags)
    wide = wide.rename_axis(None, axis=1).reset_index()
    about = long.drop_duplicates("column").set_index("column").reindex(order).reset_index()
    dictionary = pd.DataFrame([
        {"column": C.PARTICIPANT, "measure": "", "method": "", "task": "", "source": "",
         "description": "pseudonymous participant id"},
        {"column": C.SYNTHETIC, "measure": "", "method": "", "task": "", "source": "",
         "description": "1 = simulated participant"},
        *({"column": r["column"], "measure": r["measure"], "method": r[C.METHOD],
           "task": r[C.TASK], "source": r["source"],
           "description": f"{r['measure']} with {r[C.METHOD]} on {r[C.TASK]}"}
          for r in about.to_dict("records"))], columns=list(WIDE_DICTIONARY_COLUMNS))
    return wide, dictionary


def _cell_for_excel(value: object) -> object:
    """Lists and mappings (a form's raw answer) as JSON text; control characters dropped."""
    from openpyxl.cell.cell import ILLEGAL_CHARACTERS_RE

    if isinstance(value, (list, dict)):
        value = json.dumps(value)
    if isinstance(value, str):
        return ILLEGAL_CHARACTERS_RE.sub("", value)
    return value


def write_xlsx(tables: dict[str, pd.DataFrame], path) -> None:
    """Write each table as a sheet of one workbook (sheet names are the table names)."""
    with pd.ExcelWriter(path, engine="openpyxl") as writer:
        for name, frame in tables.items():
            safe = frame.copy()
            for column in safe.columns:
                if not pd.api.types.is_numeric_dtype(safe[column]):
                    safe[column] = [_cell_for_excel(v) for v in safe[column]]
            neutralise_formulas(safe).to_excel(writer, sheet_name=name[:31], index=False)
