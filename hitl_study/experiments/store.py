"""The results of an experiment: one SQLite file (WAL journal), one transaction per finished job.

A job is done when its row is committed (docs/experiments.md, "Resuming"): the demonstrations and
the policies first go into place atomically (:func:`hitl_study.atomic.replace_dir_atomically`),
then their row; an evaluation trial's row and its policy queries go in one transaction. A killed
run therefore leaves only whole rows, and a rerun redoes exactly the jobs without one.

Every SQL statement of the experiments lives here; the rest of the package calls these methods.
"""

from __future__ import annotations

import json
import sqlite3
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import pandas as pd

from hitl_study import constants as C
from hitl_study.errors import UserInputError

STORE_FILE = "results.sqlite"
SCHEMA_VERSION = "1"

_SCHEMA = f"""
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS demonstrations (
    task_key TEXT PRIMARY KEY, task TEXT NOT NULL, task_params TEXT NOT NULL, path TEXT NOT NULL,
    episodes INTEGER NOT NULL, provenance TEXT NOT NULL, wall_s REAL, finished_at TEXT);
CREATE TABLE IF NOT EXISTS policies (
    {C.POLICY_ID} TEXT PRIMARY KEY, {C.TRAIN_TASK} TEXT NOT NULL, {C.METHOD} TEXT NOT NULL,
    {C.N_DEMOS} INTEGER NOT NULL, checkpoint TEXT NOT NULL, sha256 TEXT NOT NULL,
    steps INTEGER NOT NULL, final_loss REAL, provenance TEXT NOT NULL, wall_s REAL,
    finished_at TEXT);
CREATE TABLE IF NOT EXISTS trials (
    {C.TRIAL_ID} TEXT PRIMARY KEY, {C.POLICY_ID} TEXT NOT NULL, {C.METHOD} TEXT NOT NULL,
    {C.N_DEMOS} INTEGER NOT NULL, {C.TRAIN_TASK} TEXT NOT NULL, {C.TASK} TEXT NOT NULL,
    {C.TASK_PARAMS} TEXT NOT NULL, {C.VARIANT} TEXT, {C.REGION} TEXT NOT NULL,
    {C.LAYOUT_SEED} INTEGER NOT NULL, {C.SUCCESS} INTEGER NOT NULL,
    {C.COMPLETION_TIME_S} REAL NOT NULL, {C.FAILURE_REASON} TEXT,
    {C.RESETS_REQUIRED} INTEGER NOT NULL, {C.RESETS_REQUESTED} INTEGER NOT NULL,
    {C.MODE_SWITCHES} INTEGER NOT NULL, {C.QUERIES} INTEGER NOT NULL, {C.ORIENT_MEAN_DEG} REAL,
    {C.ORIENT_MEDIAN_DEG} REAL, {C.ORIENT_MAX_DEG} REAL, {C.WALL_S} REAL, {C.FINISHED_AT} TEXT);
CREATE TABLE IF NOT EXISTS orientation_queries (
    {C.TRIAL_ID} TEXT NOT NULL, {C.QUERY} INTEGER NOT NULL, {C.T_S} REAL NOT NULL,
    {C.PROGRESS} REAL NOT NULL, {C.PHASE} TEXT, {C.PHASE_INDEX} INTEGER NOT NULL,
    {C.ERROR_DEG} REAL, PRIMARY KEY ({C.TRIAL_ID}, {C.QUERY}));
"""
_POLICY_COLUMNS = (C.POLICY_ID, C.TRAIN_TASK, C.METHOD, C.N_DEMOS, "checkpoint", "sha256", "steps",
                   "final_loss", "provenance", C.WALL_S, C.FINISHED_AT)


def now() -> str:
    """UTC now, ISO 8601 to the second (the store's ``finished_at``)."""
    return datetime.now(timezone.utc).replace(microsecond=0).isoformat()


class ExperimentStore:
    """An experiment's ``results.sqlite``; a context manager that closes the connection.

    Parameters
    ----------
    out : Path
        The experiment's directory (``<out>/results.sqlite``).
    create : bool
        Create the file and its tables when missing (``experiment run``); otherwise a missing
        file is a :class:`~hitl_study.errors.UserInputError` (``experiment report``).
    """

    def __init__(self, out: str | Path, create: bool = True) -> None:
        self.path = Path(out) / STORE_FILE
        if not create and not self.path.is_file():
            raise UserInputError(f"no {STORE_FILE}: not an experiment directory (run "
                                 "`hitl-study experiment run SPEC --out DIR` first)", path=out)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        # isolation_level=None: transactions are explicit (BEGIN IMMEDIATE ... COMMIT)
        self.db = sqlite3.connect(self.path, isolation_level=None, timeout=30.0)
        try:
            self.db.execute("PRAGMA journal_mode=WAL")
            self.db.execute("PRAGMA synchronous=FULL")  # a committed job survives a power cut too
            if create:
                self.db.executescript(_SCHEMA)
            self.db.execute("SELECT count(*) FROM trials").fetchone()
        except sqlite3.DatabaseError as exc:  # another file under the name, or a broken one
            self.db.close()
            raise UserInputError(f"not an experiment store ({exc}); expected the "
                                 f"{STORE_FILE} of `hitl-study experiment run`",
                                 path=self.path) from None

    def __enter__(self) -> ExperimentStore:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def close(self) -> None:
        self.db.close()

    def _write(self, statements: list[tuple[str, tuple]]) -> None:
        """Run ``statements`` in one write transaction: all of them are committed, or none."""
        self.db.execute("BEGIN IMMEDIATE")
        try:
            for sql, args in statements:
                self.db.execute(sql, args)
        except BaseException:
            self.db.execute("ROLLBACK")
            raise
        self.db.execute("COMMIT")

    # ------------------------------------------------------------------ the spec
    def claim(self, spec_json: str, experiment: str) -> None:
        """Record the spec this directory runs; refuse a directory that ran another one.

        Raises
        ------
        UserInputError
            The directory holds results of a different spec (its jobs' ids would mean other
            things): use another ``--out``.
        """
        row = self.db.execute("SELECT value FROM meta WHERE key = 'spec'").fetchone()
        if row is None:
            self._write([("INSERT INTO meta VALUES ('spec', ?)", (spec_json,)),
                         ("INSERT INTO meta VALUES ('schema', ?)", (SCHEMA_VERSION,))])
        elif json.loads(row[0]) != json.loads(spec_json):
            old = json.loads(row[0]).get("experiment")
            raise UserInputError(f"holds results of another spec (experiment {old!r}, not "
                                 f"{experiment!r} as given now); use a new --out",
                                 path=self.path.parent)

    def spec(self) -> dict:
        """The spec this directory ran (as its JSON dump)."""
        row = self.db.execute("SELECT value FROM meta WHERE key = 'spec'").fetchone()
        return {} if row is None else json.loads(row[0])

    # ------------------------------------------------------------------ jobs done
    def done(self, table: str) -> set[str]:
        """Ids of the finished jobs of one stage: ``demonstrations``, ``policies`` or ``trials``."""
        column = {"demonstrations": "task_key", "policies": C.POLICY_ID, "trials": C.TRIAL_ID}[table]
        return {r[0] for r in self.db.execute(f"SELECT {column} FROM {table}")}

    def add_demonstrations(self, row: dict) -> None:
        self._write([("INSERT OR REPLACE INTO demonstrations VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                      (row["task_key"], row["task"], json.dumps(row["task_params"], sort_keys=True),
                       row["path"], row["episodes"], json.dumps(row["provenance"]),
                       row[C.WALL_S], now()))])

    def add_policy(self, row: dict) -> None:
        values = {**row, "provenance": json.dumps(row["provenance"]), C.FINISHED_AT: now()}
        self._write([(f"INSERT OR REPLACE INTO policies VALUES ({', '.join('?' * len(_POLICY_COLUMNS))})",
                      tuple(values[c] for c in _POLICY_COLUMNS))])

    def add_trial(self, row: dict, queries: list[dict]) -> None:
        """One evaluation trial and its policy queries, in one transaction."""
        values = {**row, C.TASK_PARAMS: json.dumps(row[C.TASK_PARAMS], sort_keys=True),
                  C.SUCCESS: int(bool(row[C.SUCCESS])), C.FINISHED_AT: now()}
        columns = C.EXPERIMENT_TRIAL_COLUMNS
        statements = [(f"INSERT OR REPLACE INTO trials VALUES ({', '.join('?' * len(columns))})",
                       tuple(values[c] for c in columns)),
                      (f"DELETE FROM orientation_queries WHERE {C.TRIAL_ID} = ?",
                       (row[C.TRIAL_ID],))]
        statements += [(f"INSERT INTO orientation_queries VALUES ({', '.join('?' * len(C.QUERY_COLUMNS))})",
                        tuple({**q, C.TRIAL_ID: row[C.TRIAL_ID]}[c] for c in C.QUERY_COLUMNS))
                       for q in queries]
        self._write(statements)

    # ------------------------------------------------------------------ reading
    def demonstrations(self) -> pd.DataFrame:
        return pd.read_sql_query("SELECT * FROM demonstrations ORDER BY task_key", self.db)

    def policy_path(self, policy_id: str) -> str:
        """The checkpoint of a finished policy job."""
        return self.db.execute("SELECT checkpoint FROM policies WHERE policy_id = ?",
                               (policy_id,)).fetchone()[0]

    def policies(self) -> pd.DataFrame:
        return pd.read_sql_query(f"SELECT * FROM policies ORDER BY {C.POLICY_ID}", self.db)

    def trials(self) -> pd.DataFrame:
        """Every evaluation trial (:data:`~hitl_study.constants.EXPERIMENT_TRIAL_COLUMNS`),
        sorted by ``trial_id``; ``success`` as bool."""
        frame = pd.read_sql_query(f"SELECT * FROM trials ORDER BY {C.TRIAL_ID}", self.db)
        frame[C.SUCCESS] = frame[C.SUCCESS].astype(bool)
        return frame

    def queries(self) -> pd.DataFrame:
        """Every policy query of every trial (:data:`~hitl_study.constants.QUERY_COLUMNS`)."""
        return pd.read_sql_query(
            f"SELECT * FROM orientation_queries ORDER BY {C.TRIAL_ID}, {C.QUERY}", self.db)


__all__ = ["STORE_FILE", "ExperimentStore", "now"]
