"""The study store: one SQLite file per study data directory, committed as things happen.

Every finished trial, every event and every form answer is its own transaction (WAL journal,
``synchronous=FULL``), so killing the process at any moment loses at most the trial in progress.
A trial row is written when the trial starts (``status='running'``) and completed when it ends; a
resumed session marks running rows ``interrupted`` (kept for audit) and reruns that trial as a new
attempt, so every trial ends up completed exactly once. Per-trial trajectories are compressed NumPy
files under ``trajectories/``, referenced from the trial row and never overwritten.

Which files open as a store is :mod:`hitl_study.study.store_file`'s concern (only a missing file
starts a new one), as is the one retry loop on a locked store; the read-only queries are
:mod:`hitl_study.study.store_queries`'; one process per participant is :mod:`hitl_study.study.claims`';
a session's records taken out of one store and committed whole into another (a session run on
a Ray worker) are :mod:`hitl_study.study.store_records`'.
"""

from __future__ import annotations

import json
import sqlite3
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from hitl_study.errors import UserInputError
from hitl_study.study.claims import ParticipantClaim
from hitl_study.study.trajectory_file import write_trajectory_file
from hitl_study.study.counterbalance import next_slot
from hitl_study.study.store_file import (SCHEMA_VERSION, create_store_file, is_lock_error, open_store_file,
                                         prepare_data_dir, retry_while_locked)
from hitl_study.study.store_queries import StoreQueries
from hitl_study.study.store_records import SessionRecords
from hitl_study.types import SessionStatus, TrialOutcome

__all__ = ["DB_NAME", "SCHEMA_VERSION", "SessionRow", "Store", "StoreLockedError", "now_iso",
           "retry_while_locked"]

DB_NAME = "study.sqlite"


def now_iso() -> str:
    """UTC timestamp with milliseconds, ISO 8601."""
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds")


@dataclass(frozen=True)
class SessionRow:
    id: int
    participant: str
    study: str
    status: str
    slot: int
    counterbalance_row: int
    method_order: list[str]
    seed: int
    synthetic: bool
    provenance: dict


class Store(StoreQueries, SessionRecords):
    """The SQLite store of one study data directory.

    Its read-only queries (events, trials, export records ...) are :class:`StoreQueries`'; taking
    a session's records out and committing them whole are :class:`SessionRecords`'.

    Parameters
    ----------
    data_dir : str or Path
        Created when missing. Holds ``study.sqlite``, ``trajectories/`` and ``locks/``. Only a
        missing ``study.sqlite`` starts a new store (:mod:`hitl_study.study.store_file`).

    Raises
    ------
    UserInputError
        The directory is a file or cannot be written; ``study.sqlite`` is empty, foreign, corrupt,
        of another schema version, or locked by another process for too long.
    """

    def __init__(self, data_dir: str | Path) -> None:
        self.data_dir = Path(data_dir)
        prepare_data_dir(self.data_dir)
        self.path = self.data_dir / DB_NAME
        self.trajectory_dir = self.data_dir / "trajectories"
        self._claims: dict[str, ParticipantClaim] = {}
        if not self.path.exists():
            create_store_file(self.path)
        self.db = open_store_file(self.path)

    @classmethod
    def existing(cls, data_dir: str | Path) -> "Store":
        """Open the store of a data directory that must already hold one (export, status, ...).

        Raises
        ------
        UserInputError
            The directory is missing or a file, or holds no ``study.sqlite``; or as :class:`Store`.
        """
        data_dir = Path(data_dir)
        if data_dir.is_file():
            raise UserInputError("is a file: pass the data directory that holds the study store",
                                 path=data_dir)
        if not data_dir.is_dir():
            raise UserInputError("no such data directory", path=data_dir)
        if not (data_dir / DB_NAME).exists():
            raise UserInputError(f"no study store ({DB_NAME}) in this directory", path=data_dir)
        return cls(data_dir)

    def transaction(self) -> "_Transaction":
        """Context manager for one committed unit of work."""
        return _Transaction(self.db, self.path)

    def close(self) -> None:
        for claim in self._claims.values():
            claim.release()
        self._claims.clear()
        self.db.close()

    def claim(self, participant: str) -> None:
        """Claim ``participant`` for this process until the store is closed.

        Raises
        ------
        UserInputError
            Another process runs this participant now.
        """
        if participant not in self._claims:  # a second claim by this store is the same claim
            self._claims[participant] = ParticipantClaim(self.data_dir, participant)

    def __enter__(self) -> "Store":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- meta ---------------------------------------------------------------------------------
    def get_meta(self, key: str) -> str | None:
        row = self.db.execute("SELECT value FROM meta WHERE key=?", (key,)).fetchone()
        return None if row is None else row[0]

    def set_meta(self, key: str, value: str) -> None:
        with self.transaction():
            self.db.execute(
                "INSERT INTO meta (key, value) VALUES (?, ?) "
                "ON CONFLICT(key) DO UPDATE SET value=excluded.value",
                (key, value),
            )

    # --- sessions -----------------------------------------------------------------------------
    def session_for(self, participant: str) -> SessionRow | None:
        row = self.db.execute("SELECT * FROM sessions WHERE participant=?", (participant,)).fetchone()
        return None if row is None else _session(row)

    def sessions(self) -> list[SessionRow]:
        return [_session(r) for r in self.db.execute("SELECT * FROM sessions ORDER BY id")]

    def slots(self) -> tuple[list[int], list[int]]:
        """(completed slots, slots held by running or interrupted sessions)."""
        completed, held = [], []
        for row in self.db.execute("SELECT slot, status FROM sessions"):
            if row["status"] == SessionStatus.COMPLETED:
                completed.append(row["slot"])
            elif row["status"] in (SessionStatus.RUNNING, SessionStatus.INTERRUPTED):
                held.append(row["slot"])
        return completed, held

    def bind_study(self, study: str) -> str:
        """Name the store's study when it has none yet; returns the study it belongs to."""
        with self.transaction():
            self.db.execute("INSERT OR IGNORE INTO meta (key, value) VALUES ('study', ?)", (study,))
            return self.db.execute("SELECT value FROM meta WHERE key='study'").fetchone()[0]

    def register_session(
        self,
        participant: str,
        study: str,
        *,
        seed: int,
        synthetic: bool,
        assign: Callable[[int], tuple[list[str], int, dict]],
    ) -> SessionRow:
        """Choose the next free counterbalancing slot and insert a running session, atomically.

        The slot is read and the session written in one ``BEGIN IMMEDIATE`` transaction, so
        processes registering participants at the same moment never share a slot.

        Parameters
        ----------
        participant, study : str
        seed : int
            The session seed.
        synthetic : bool
        assign : callable
            ``slot -> (method order, counterbalance row, provenance)`` (the protocol's scheme).

        Returns
        -------
        SessionRow
        """
        with self.transaction():
            completed, held = self.slots()
            slot = next_slot(completed, held)
            order, row, provenance = assign(slot)
            self.db.execute(
                "INSERT OR IGNORE INTO participants (id, created_at, synthetic) VALUES (?, ?, ?)",
                (participant, now_iso(), int(synthetic)),
            )
            self.db.execute(
                "INSERT INTO sessions (participant, study, status, slot, counterbalance_row, "
                "method_order, seed, synthetic, provenance, started_at) "
                "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (participant, study, SessionStatus.RUNNING, slot, row, json.dumps(order), seed,
                 int(synthetic), json.dumps(provenance), now_iso()),
            )
        return self.session_for(participant)  # type: ignore[return-value]

    def next_slot(self) -> int:
        """The slot the next new participant would take (see :func:`counterbalance.next_slot`)."""
        return next_slot(*self.slots())

    def set_session_status(self, session_id: int, status: SessionStatus, note: str | None = None) -> None:
        ended = now_iso() if status in (SessionStatus.COMPLETED, SessionStatus.WITHDRAWN) else None
        with self.transaction():
            self.db.execute(
                "UPDATE sessions SET status=?, ended_at=COALESCE(?, ended_at), "
                "note=COALESCE(?, note) WHERE id=?",
                (status, ended, note, session_id),
            )

    def mark_running_interrupted(self, session_id: int) -> int:
        """Mark the session's unfinished trials interrupted (on resume); returns how many."""
        with self.transaction():
            cursor = self.db.execute(
                "UPDATE trials SET status='interrupted', ended_at=? "
                "WHERE session_id=? AND status='running'",
                (now_iso(), session_id),
            )
        return cursor.rowcount

    # --- blocks -------------------------------------------------------------------------------
    def block(self, session_id: int, position: int) -> sqlite3.Row | None:
        return self.db.execute(
            "SELECT * FROM blocks WHERE session_id=? AND position=?", (session_id, position)
        ).fetchone()

    def start_block(self, session_id: int, position: int, method: str, task: str) -> int:
        existing = self.block(session_id, position)
        if existing is not None:
            if (existing["method"], existing["task"]) != (method, task):
                raise UserInputError(
                    f"block {position} of this session was {existing['method']} x "
                    f"{existing['task']}, the protocol now says {method} x {task}: the protocol "
                    "changed since the session started"
                )
            return int(existing["id"])
        with self.transaction():
            cursor = self.db.execute(
                "INSERT INTO blocks (session_id, position, method, task, status, started_at) "
                "VALUES (?, ?, ?, ?, 'running', ?)",
                (session_id, position, method, task, now_iso()),
            )
        return int(cursor.lastrowid)

    def complete_block(self, block_id: int) -> None:
        with self.transaction():
            self.db.execute(
                "UPDATE blocks SET status='completed', ended_at=? WHERE id=?", (now_iso(), block_id)
            )

    # --- trials -------------------------------------------------------------------------------
    def start_trial(self, session_id: int, block_id: int, trial: int, seed: int) -> tuple[int, int]:
        """Insert a running trial attempt; returns (trial row id, attempt number)."""
        with self.transaction():
            row = self.db.execute(
                "SELECT COALESCE(MAX(attempt), 0) FROM trials WHERE block_id=? AND trial=?",
                (block_id, trial),
            ).fetchone()
            attempt = int(row[0]) + 1
            cursor = self.db.execute(
                "INSERT INTO trials (session_id, block_id, trial, attempt, seed, status, started_at) "
                "VALUES (?, ?, ?, ?, ?, 'running', ?)",
                (session_id, block_id, trial, attempt, seed, now_iso()),
            )
        return int(cursor.lastrowid), attempt

    def finish_trial(
        self,
        trial_id: int,
        *,
        outcome: TrialOutcome,
        completion_time_s: float,
        resets_required: int,
        resets_requested: int,
        mode_switches: int,
        trajectory: str | None,
        rt_factor: float | None = None,
    ) -> None:
        """Complete a trial; ``rt_factor`` is that of a paced (live) trial, None otherwise."""
        with self.transaction():
            self.db.execute(
                "UPDATE trials SET status='completed', outcome=?, completion_time_s=?, success=?, "
                "timed_out=?, resets_required=?, resets_requested=?, mode_switches=?, rt_factor=?, "
                "trajectory=?, ended_at=? WHERE id=?",
                (outcome, completion_time_s, int(outcome == TrialOutcome.SUCCESS),
                 int(outcome == TrialOutcome.TIMEOUT), resets_required, resets_requested,
                 mode_switches, rt_factor, trajectory, now_iso(), trial_id),
            )

    def write_trajectory(self, name: str, columns: list[str], rows: np.ndarray) -> str:
        """Write a trajectory as ``trajectories/<name>.npz`` (atomic, never replacing a file:
        :func:`~hitl_study.study.trajectory_file.write_trajectory_file`); the relative path."""
        path = write_trajectory_file(self.trajectory_dir, name, columns, rows)
        return str(path.relative_to(self.data_dir))

    # --- events -------------------------------------------------------------------------------
    def add_event(
        self,
        session_id: int,
        kind: str,
        *,
        block_id: int | None = None,
        trial_id: int | None = None,
        t_s: float | None = None,
        data: dict | None = None,
    ) -> None:
        with self.transaction():
            self.db.execute(
                "INSERT INTO events (session_id, block_id, trial_id, kind, t_s, at, data) "
                "VALUES (?, ?, ?, ?, ?, ?, ?)",
                (session_id, block_id, trial_id, kind, t_s, now_iso(), json.dumps(data or {})),
            )

    # --- forms and answers ---------------------------------------------------------------------
    def form_row(self, session_id: int, method: str, task: str, form: str) -> sqlite3.Row | None:
        return self.db.execute(
            "SELECT * FROM forms WHERE session_id=? AND method=? AND task=? AND form=?",
            (session_id, method, task, form),
        ).fetchone()

    def start_form(
        self, session_id: int, method: str, task: str, form: str, presentation: dict, synthetic: bool
    ) -> int:
        existing = self.form_row(session_id, method, task, form)
        if existing is not None:
            return int(existing["id"])
        with self.transaction():
            cursor = self.db.execute(
                "INSERT INTO forms (session_id, method, task, form, status, synthetic, presentation, "
                "started_at) VALUES (?, ?, ?, ?, 'running', ?, ?, ?)",
                (session_id, method, task, form, int(synthetic), json.dumps(presentation), now_iso()),
            )
        return int(cursor.lastrowid)

    def save_answer(
        self, form_id: int, item: str, raw: Any, score: float | None, response_time_s: float
    ) -> None:
        """Commit one answer; answering an item again (going back) replaces it and counts a revision."""
        with self.transaction():
            self.db.execute(
                "INSERT INTO answers (form_id, item, raw, score, response_time_s, answered_at) "
                "VALUES (?, ?, ?, ?, ?, ?) ON CONFLICT(form_id, item) DO UPDATE SET "
                "raw=excluded.raw, score=excluded.score, response_time_s=excluded.response_time_s, "
                "answered_at=excluded.answered_at, revisions=answers.revisions + 1",
                (form_id, item, json.dumps(raw), score, response_time_s, now_iso()),
            )

    def complete_form(self, form_id: int, scores: dict[str, float]) -> None:
        with self.transaction():
            self.db.execute(
                "UPDATE forms SET status='completed', scores=?, completed_at=? WHERE id=?",
                (json.dumps(scores), now_iso(), form_id),
            )

    def form_completed(self, form_id: int) -> bool:
        row = self.db.execute("SELECT status FROM forms WHERE id=?", (form_id,)).fetchone()
        return row is not None and row[0] == "completed"


class StoreLockedError(UserInputError, sqlite3.OperationalError):
    """Another process held the write lock past the busy timeout.

    One line at the CLI, like any user-facing error; still an ``OperationalError`` whose text says
    "locked", so a caller that retries on a locked database (``simulate``'s workers) still does.
    """


class _Transaction:
    def __init__(self, db: sqlite3.Connection, path: Path) -> None:
        self.db = db
        self.path = path

    def __enter__(self) -> None:
        try:
            self.db.execute("BEGIN IMMEDIATE")
        except sqlite3.OperationalError as exc:
            if not is_lock_error(exc):
                raise
            # the busy timeout has passed: another process has held the write lock that long
            raise StoreLockedError(f"store is locked by another process ({exc})", path=self.path) from None

    def __exit__(self, exc_type: object, *rest: object) -> None:
        self.db.execute("ROLLBACK" if exc_type else "COMMIT")


def _session(row: sqlite3.Row) -> SessionRow:
    return SessionRow(
        id=row["id"],
        participant=row["participant"],
        study=row["study"],
        status=row["status"],
        slot=row["slot"],
        counterbalance_row=row["counterbalance_row"],
        method_order=json.loads(row["method_order"]),
        seed=row["seed"],
        synthetic=bool(row["synthetic"]),
        provenance=json.loads(row["provenance"]),
    )
