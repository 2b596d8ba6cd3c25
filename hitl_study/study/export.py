"""Export the store as tidy long tables (the only input the analysis reads).

``trials`` (one row per completed trial), ``answers`` (one row per answered item of a completed
form), ``scores`` (one row per scale of a completed form), ``sessions`` (one row per session),
``methods`` (what ran: one row per participant x method x task), a data dictionary describing every
column, and ``provenance.json``. The output directory is replaced as a whole
(:func:`hitl_study.atomic.replace_dir_atomically`): a killed export leaves the previous complete
export or none.
"""

from __future__ import annotations

import io
import json
from dataclasses import replace
from pathlib import Path

import pandas as pd

from hitl_study import constants as C
from hitl_study.atomic import check_replaceable, replace_dir_atomically
from hitl_study.csv_safe import write_csv
from hitl_study.errors import UserInputError
from hitl_study.portable import without_absolute_paths
from hitl_study.study.export_formats import wide_table, write_xlsx
from hitl_study.study.store import Store, now_iso
from hitl_study.types import SessionStatus

FORMATS = ("csv", "parquet", "wide", "xlsx")
WIDE_FILE = "wide.csv"
WIDE_DICTIONARY_FILE = "wide_dictionary.csv"
XLSX_FILE = "study.xlsx"
# the sessions' statuses as the dictionary words them: "running, interrupted, completed or withdrawn"
_STATUS_WORDS = ", ".join(list(SessionStatus)[:-1]) + f" or {list(SessionStatus)[-1]}"
DICTIONARY_FILE = "data_dictionary.csv"
PROVENANCE_FILE = "provenance.json"

DICTIONARY = {
    "trials": {
        C.STUDY: "study id from the protocol",
        C.PARTICIPANT: "pseudonymous participant id",
        C.SESSION: "session number in the store",
        C.BLOCK: "1-based position of the method x task block in the session",
        C.ORDER_POSITION: "1-based position of the method in the participant's counterbalanced order",
        C.METHOD: "method id (the controller name unless the protocol names it)",
        C.TASK: "task id",
        C.TRIAL: "1-based trial number within the block",
        C.COMPLETION_TIME_S: "seconds from start to success/failure, pauses excluded; the timeout for a timed-out trial",
        C.SUCCESS: "1 = task completed, 0 = failure or timeout",
        C.TIMED_OUT: "1 = the trial reached the protocol's timeout",
        C.RESETS_REQUIRED: "resets forced by the scene (object knocked over, dropped out of reach or outside the target, stuck) or called by the experimenter",
        C.RESETS_REQUESTED: "resets the participant asked for",
        C.MODE_SWITCHES: "mode switches reported by the controller",
        C.RT_FACTOR: "live trials: simulated seconds per wall-clock second while the trial ran (pauses and reset rebuilds left out; 1 = real time); empty for simulated participants, who run as fast as the machine allows",
        C.STARTED_AT: "UTC start of the trial (ISO 8601)",
        C.ENDED_AT: "UTC end of the trial (ISO 8601)",
        C.SYNTHETIC: "1 = simulated participant",
    },
    "answers": {
        C.STUDY: "study id",
        C.PARTICIPANT: "pseudonymous participant id",
        C.SESSION: "session number in the store",
        C.METHOD: "method id the form was about",
        C.TASK: f"task id, or '{C.ALL_TASKS}' for a form given after a whole method",
        C.FORM: "form name",
        C.ITEM: "item id (pairwise comparisons: 'left__vs__right' of the pair as defined)",
        C.RAW: "the answer as given",
        C.SCORE: "the item's scored value (reverse coding applied); empty where an item has none",
        C.RESPONSE_TIME_S: "seconds from showing the item to its confirmed answer",
        C.SYNTHETIC: "1 = simulated participant",
    },
    "scores": {
        C.STUDY: "study id",
        C.PARTICIPANT: "pseudonymous participant id",
        C.SESSION: "session number in the store",
        C.METHOD: "method id",
        C.TASK: f"task id, or '{C.ALL_TASKS}'",
        C.FORM: "form name",
        C.SCALE: f"scale name: Likert item id, '{C.TLX_RAW}', '{C.TLX_WEIGHTED}', NASA-TLX subscale, '{C.SUS_SCORE}'",
        C.SCORE: "the scale's score",
        C.SYNTHETIC: "1 = simulated participant",
    },
    "sessions": {
        C.STUDY: "study id",
        C.PARTICIPANT: "pseudonymous participant id",
        C.SESSION: "session number in the store",
        "status": _STATUS_WORDS,
        "counterbalance_row": "row of the counterbalancing square",
        "method_order": "the participant's method order, separated by '>'",
        "seed": "session seed",
        C.STARTED_AT: "UTC start",
        C.ENDED_AT: "UTC end",
        C.SYNTHETIC: "1 = simulated participant",
    },
    "methods": {
        C.STUDY: "study id",
        C.PARTICIPANT: "pseudonymous participant id",
        C.SESSION: "session number in the store",
        C.METHOD: "method id",
        C.TASK: "task id (a checkpoint is per task); empty for a session recorded before methods were",
        "controller": "registered controller name",
        "params": "the controller's resolved config as JSON: every parameter, defaults filled in",
        "checkpoint": "policy checkpoint loaded for this task, relative to the data directory or the repository; empty for controllers without one",
        "checkpoint_sha256": "SHA-256 of the checkpoint file",
        "checkpoint_missing": "why no checkpoint was found when the session started (it is loaded at the block)",
        "training_steps": "training steps of the checkpoint",
        "training_seed": "training seed of the checkpoint",
        "demos_sha256": "SHA-256 of the demonstrations the checkpoint was trained on",
        "training": "the checkpoint's whole training provenance as JSON",
        C.SYNTHETIC: "1 = simulated participant",
    },
}


def trials_table(store: Store) -> pd.DataFrame:
    """One row per completed trial, columns :data:`hitl_study.constants.TRIAL_COLUMNS`."""
    rows = store.completed_trial_records()
    frame = pd.DataFrame(rows, columns=[*C.TRIAL_COLUMNS, "method_order"])
    if len(frame):
        frame[C.ORDER_POSITION] = [
            json.loads(order).index(method) + 1
            for order, method in zip(frame["method_order"], frame[C.METHOD])
        ]
    return frame[list(C.TRIAL_COLUMNS)]


def answers_table(store: Store) -> pd.DataFrame:
    """One row per answered item of a completed form, columns :data:`ANSWER_COLUMNS`."""
    rows = store.completed_answer_records()
    frame = pd.DataFrame(rows, columns=list(C.ANSWER_COLUMNS))
    frame[C.RAW] = [json.loads(v) for v in frame[C.RAW]]
    return frame


def scores_table(store: Store) -> pd.DataFrame:
    """One row per scale of a completed form, columns :data:`SCORE_COLUMNS`."""
    records = []
    rows = store.completed_form_records()
    for r in rows:
        for scale, score in json.loads(r["scores"] or "{}").items():
            records.append({
                C.STUDY: r["study"], C.PARTICIPANT: r["participant"], C.SESSION: r["session"],
                C.METHOD: r["method"], C.TASK: r["task"], C.FORM: r["form"], C.SCALE: scale,
                C.SCORE: score, C.SYNTHETIC: r["synthetic"],
            })
    return pd.DataFrame(records, columns=list(C.SCORE_COLUMNS))


def sessions_table(store: Store) -> pd.DataFrame:
    rows = store.session_records()
    frame = pd.DataFrame(rows, columns=list(DICTIONARY["sessions"]))
    frame["method_order"] = [">".join(json.loads(v)) for v in frame["method_order"]]
    return frame


def _method_rows(session) -> list[dict]:
    base = {C.STUDY: session.study, C.PARTICIPANT: session.participant, C.SESSION: session.id,
            C.SYNTHETIC: int(session.synthetic)}
    recorded = session.provenance.get("methods")
    if recorded is None:  # recorded before sessions kept their methods: the names only
        return [{**base, C.METHOD: method} for method in session.method_order]
    rows = []
    for method in recorded:
        about = {**base, C.METHOD: method["method"], "controller": method["controller"],
                 "params": json.dumps(method["params"], sort_keys=True)}
        for task, checkpoint in (method["checkpoints"] or {None: {}}).items():
            training = checkpoint.get("training")
            rows.append({
                **about, C.TASK: task, "checkpoint": checkpoint.get("path"),
                "checkpoint_sha256": checkpoint.get("sha256"),
                "checkpoint_missing": checkpoint.get("missing"),
                "training_steps": (training or {}).get("steps"),
                "training_seed": (training or {}).get("seed"),
                "demos_sha256": (training or {}).get("demos_sha256"),
                "training": None if training is None else json.dumps(training, sort_keys=True),
            })
    return rows


def methods_table(store: Store) -> pd.DataFrame:
    """One row per participant x method x task: the controller, its resolved config, the checkpoint.

    A method without a checkpoint has one row with an empty ``task``.
    """
    rows = [row for session in store.sessions() for row in _method_rows(session)]
    return pd.DataFrame(rows, columns=list(DICTIONARY["methods"]))


def study_provenance(store: Store) -> dict:
    """Study-level provenance for ``provenance.json``.

    Returns
    -------
    dict
        ``study``, ``protocol_hash`` (the protocol's SHA-256; several joined by ``,`` if sessions ran
        under different versions), ``protocol_paths``, ``hitl_study_versions``, ``packages`` (of the
        latest session), ``exported_at``, and ``sessions`` (participant -> that session's
        provenance). No absolute path, also not from sessions recorded before that rule.
    """
    sessions = [replace(s, provenance=without_absolute_paths(s.provenance, (store.data_dir,)))
                for s in store.sessions()]
    hashes = sorted({s.provenance.get("protocol_sha256", "") for s in sessions} - {""})
    return {
        "study": store.get_meta("study"),
        "protocol_hash": ",".join(hashes) or None,
        "protocol_paths": sorted({s.provenance.get("protocol_path", "") for s in sessions} - {""}),
        "hitl_study_versions": sorted({s.provenance.get("hitl_study_version", "") for s in sessions}
                                      - {""}),
        "packages": sessions[-1].provenance.get("packages", {}) if sessions else {},
        "exported_at": now_iso(),
        "sessions": {s.participant: s.provenance for s in sessions},
    }


def _like_the_csv(frame: pd.DataFrame) -> pd.DataFrame:
    """``frame`` as ``pandas.read_csv`` reads its CSV: a parquet export has the CSV's dtypes."""
    return pd.read_csv(io.StringIO(frame.to_csv(index=False)), low_memory=False)


def _check_inputs(data_dir: Path, fmt: str, out: Path) -> None:
    check_replaceable(out, legacy_markers=(DICTIONARY_FILE,))  # before the store is opened
    if fmt not in FORMATS:
        raise UserInputError(f"--format {fmt!r}: expected {', '.join(FORMATS)}")
    if fmt == "xlsx":
        import openpyxl  # noqa: F401  (a missing extra is named in one line, before any work)


def read_tables(store: Store) -> dict[str, pd.DataFrame]:
    """Every exported table of ``store``, by name."""
    return {"trials": trials_table(store), "answers": answers_table(store),
            "scores": scores_table(store), "sessions": sessions_table(store),
            "methods": methods_table(store)}


def _write_tidy(tables: dict, dictionary: pd.DataFrame, tmp: Path, fmt: str) -> dict:
    """``<table>.csv`` (formula-safe) or ``<table>.parquet`` (the CSV's dtypes) per table."""
    written = {}
    for name, frame in tables.items():
        path = tmp / f"{name}.{fmt}"
        if fmt == "csv":
            write_csv(frame, path)
        else:
            _like_the_csv(frame).to_parquet(path, index=False)
        written[name] = (path, len(frame))
    return written


def _write_wide(tables: dict, dictionary: pd.DataFrame, tmp: Path, fmt: str) -> dict:
    """wide.csv (one row per participant) and wide_dictionary.csv (what each column is)."""
    wide, about = wide_table(tables["trials"], tables["scores"])
    write_csv(wide, tmp / WIDE_FILE)
    write_csv(about, tmp / WIDE_DICTIONARY_FILE)
    return {"wide": (tmp / WIDE_FILE, len(wide)),
            "wide_dictionary": (tmp / WIDE_DICTIONARY_FILE, len(about))}


def _write_workbook(tables: dict, dictionary: pd.DataFrame, tmp: Path, fmt: str) -> dict:
    """study.xlsx: one sheet per tidy table plus the data dictionary."""
    write_xlsx({**tables, "data_dictionary": dictionary}, tmp / XLSX_FILE)
    return {"xlsx": (tmp / XLSX_FILE, sum(len(f) for f in tables.values()))}


#: --format -> the function writing that layout's files into the new export directory
WRITERS = {"csv": _write_tidy, "parquet": _write_tidy, "wide": _write_wide,
           "xlsx": _write_workbook}


def export_study(data_dir: str | Path, out_dir: str | Path | None = None, fmt: str = "csv") -> dict:
    """Write the tidy tables of a study data directory.

    Parameters
    ----------
    data_dir : str or Path
        A directory holding ``study.sqlite``.
    out_dir : str or Path, optional
        Where to write; defaults to ``data_dir / "export"``. Replaced as a whole, so it must be
        new, empty or an earlier export.
    fmt : {"csv", "parquet", "wide", "xlsx"}
        ``csv``: ``<table>.csv`` with formula-safe text cells (:mod:`hitl_study.csv_safe`).
        ``parquet``: ``<table>.parquet`` with the columns and dtypes that reading the CSV gives.
        ``wide``: ``wide.csv``, one row per participant, and ``wide_dictionary.csv``
        (:mod:`hitl_study.study.export_formats`). ``xlsx``: ``study.xlsx``, the tidy tables as
        sheets (the ``xlsx`` extra). The data dictionary is CSV every time.

    Returns
    -------
    dict
        Table (or file) name -> written path, plus ``rows`` (name -> row count; for xlsx the
        rows of all sheets).

    Raises
    ------
    UserInputError
        Bad format, no store, or an output that is a file, holds foreign files or cannot be
        written; raised before anything is written.
    """
    data_dir = Path(data_dir)
    out = Path(out_dir) if out_dir is not None else data_dir / "export"
    _check_inputs(data_dir, fmt, out)
    with Store.existing(data_dir) as store:
        tables = read_tables(store)
        provenance = study_provenance(store)
    dictionary = pd.DataFrame(
        [{"table": t, "column": c, "description": d} for t, cols in DICTIONARY.items()
         for c, d in cols.items()]
    )
    written: dict = {"rows": {}}
    with replace_dir_atomically(out, legacy_markers=(DICTIONARY_FILE,)) as tmp:
        for name, (path, rows) in WRITERS[fmt](tables, dictionary, tmp, fmt).items():
            written[name] = str(out / path.name)
            written["rows"][name] = rows
        write_csv(dictionary, tmp / DICTIONARY_FILE)
        (tmp / PROVENANCE_FILE).write_text(json.dumps(provenance, indent=2), encoding="utf-8")
    written["data_dictionary"] = str(out / DICTIONARY_FILE)
    written["provenance"] = str(out / PROVENANCE_FILE)
    return written
