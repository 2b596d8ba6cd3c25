"""One session's complete records, taken out of one store and committed whole into another.

A session run away from the study's store (a Ray task on another machine, docs/scale_out.md) runs
into a scratch store of its own, seeded with the session row the driver claimed
(:meth:`SessionRecords.adopt_session`). When it ends, :meth:`SessionRecords.records_of`
reads everything the store holds for it (its participant and session rows, blocks, trial
attempts, events, forms, answers, and the trajectory files' columns and data) as plain,
picklable values; the driver commits them to the real store in one write transaction
(:meth:`SessionRecords.commit_session_records`), so a session is there whole or not at all.

Mixed into :class:`hitl_study.study.store.Store`, like :mod:`hitl_study.study.store_queries`:
every SQL statement of the package stays in the store's modules.
"""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path
from typing import Any

from hitl_study.errors import UserInputError
from hitl_study.study.trajectory_file import read_trajectory_file
from hitl_study.types import SessionStatus

__all__ = ["SessionRecords"]

#: The tables holding a session's rows below the session row, in the order they are committed
#: (each refers only to tables before it), with the columns that refer to those earlier rows.
CHILD_TABLES = (("blocks", ("session_id",)),
                ("trials", ("session_id", "block_id")),
                ("forms", ("session_id",)),
                ("events", ("session_id", "block_id", "trial_id")),
                ("answers", ("form_id",)))
#: Which table's ids each referring column holds.
_REFERS_TO = {"session_id": "sessions", "block_id": "blocks", "trial_id": "trials",
              "form_id": "forms"}
#: The session row's columns a finished run changes; the rest is the driver's claim.
_RUN_COLUMNS = ("status", "ended_at", "note")


class SessionRecords:
    """Taking one session's records out of a store and committing them to another.

    Needs ``self.db`` (an open store connection), ``self.data_dir``, ``self.transaction()`` and
    ``self.write_trajectory`` (:class:`~hitl_study.study.store.Store`).
    """

    db: sqlite3.Connection
    data_dir: Path

    def records_of(self, participant: str) -> dict[str, Any]:
        """Everything the store holds for ``participant``'s session, as plain values.

        Returns
        -------
        dict
            ``participant`` and ``session`` (the rows, as column -> value dicts), ``blocks``,
            ``trials``, ``forms``, ``events``, ``answers`` (lists of such dicts, in id order), and
            ``trajectories``: a trial row's ``trajectory`` path -> ``(columns, data)`` of that
            file.

        Raises
        ------
        UserInputError
            No session for ``participant``.
        """
        session = self._row("SELECT * FROM sessions WHERE participant=?", (participant,))
        if session is None:
            raise UserInputError(f"participant {participant!r} has no session", path=self.data_dir)
        records: dict[str, Any] = {
            "participant": self._row("SELECT * FROM participants WHERE id=?", (participant,)),
            "session": session}
        sid = session["id"]
        records["blocks"] = self._rows("SELECT * FROM blocks WHERE session_id=? ORDER BY id", sid)
        records["trials"] = self._rows("SELECT * FROM trials WHERE session_id=? ORDER BY id", sid)
        records["forms"] = self._rows("SELECT * FROM forms WHERE session_id=? ORDER BY id", sid)
        records["events"] = self._rows("SELECT * FROM events WHERE session_id=? ORDER BY id", sid)
        records["answers"] = self._rows(
            "SELECT a.* FROM answers a JOIN forms f ON a.form_id = f.id WHERE f.session_id=? "
            "ORDER BY a.id", sid)
        records["trajectories"] = {
            t["trajectory"]: read_trajectory_file(self.data_dir / t["trajectory"])
            for t in records["trials"] if t["trajectory"]}
        return records

    def adopt_session(self, records: dict[str, Any], study: str) -> None:
        """Insert a session claimed in another store (its participant and session rows, ids
        kept) into this one, which holds no session of that participant yet, bound to ``study``.
        """
        with self.transaction():  # type: ignore[attr-defined]
            self.db.execute("INSERT OR IGNORE INTO meta (key, value) VALUES ('study', ?)", (study,))
            for table in ("participants", "sessions"):
                row = records["participant" if table == "participants" else "session"]
                self._insert(table, row)

    def commit_session_records(self, records: dict[str, Any]) -> None:
        """Commit a session run elsewhere onto the session claimed for it here.

        The trajectory files are written first (never replacing a file), then every row in one
        write transaction: new ids, references mapped onto them, and the session row's status,
        end and note from the run. A process killed before that transaction commits leaves the
        claim as it was, to be run again; at worst an unreferenced trajectory file stays behind.

        Parameters
        ----------
        records : dict
            :meth:`records_of` of the store the session ran in.

        Raises
        ------
        UserInputError
            The claimed session here is missing, completed, holds rows of its own (a run
            recorded trial by trial), or another slot, order or seed than the run's.
        """
        ran = records["session"]
        paths = {old: self._write_trajectory_copy(old, columns, data)
                 for old, (columns, data) in records["trajectories"].items()}
        with self.transaction():  # type: ignore[attr-defined]
            claim = self._row("SELECT * FROM sessions WHERE participant=?", (ran["participant"],))
            self._check_claim(claim, ran)
            new_ids = {"sessions": {ran["id"]: claim["id"]}}
            for table, references in CHILD_TABLES:
                new_ids[table] = {}
                for row in records[table]:
                    values = {k: v for k, v in row.items() if k != "id"}
                    for column in references:
                        if values[column] is not None:
                            values[column] = new_ids[_REFERS_TO[column]][values[column]]
                    if table == "trials" and values["trajectory"]:
                        values["trajectory"] = paths[values["trajectory"]]
                    new_ids[table][row["id"]] = self._insert(table, values)
            self.db.execute(
                f"UPDATE sessions SET {', '.join(f'{c}=?' for c in _RUN_COLUMNS)} WHERE id=?",
                (*(ran[c] for c in _RUN_COLUMNS), claim["id"]))

    def _check_claim(self, claim: dict | None, ran: dict) -> None:
        participant = ran["participant"]
        if claim is None:
            raise UserInputError(f"participant {participant!r} has no claimed session to commit "
                                 "to", path=self.data_dir)
        if claim["status"] == SessionStatus.COMPLETED:
            raise UserInputError(f"participant {participant!r} has already completed this study",
                                 path=self.data_dir)
        if self._row("SELECT id FROM blocks WHERE session_id=?", (claim["id"],)) is not None:
            raise UserInputError(
                f"participant {participant!r}'s unfinished session has recorded blocks (a run "
                "recorded trial by trial): finish it with --backend local", path=self.data_dir)
        for key in ("slot", "counterbalance_row", "method_order", "seed"):
            if claim[key] != ran[key]:
                raise UserInputError(f"participant {participant!r}'s run has {key} "
                                     f"{json.dumps(ran[key])}, its claim {json.dumps(claim[key])}",
                                     path=self.data_dir)

    def _write_trajectory_copy(self, old: str, columns: list[str], data: Any) -> str:
        """Write a run's trajectory under the name it had there (relative to ``trajectories/``)."""
        name = Path(old).relative_to("trajectories").with_suffix("")
        return self.write_trajectory(str(name), columns, data)  # type: ignore[attr-defined]

    def _insert(self, table: str, values: dict[str, Any]) -> int:
        columns = list(values)
        cursor = self.db.execute(
            f"INSERT INTO {table} ({', '.join(columns)}) VALUES ({', '.join('?' * len(columns))})",
            [values[c] for c in columns])
        return int(cursor.lastrowid)

    def _row(self, sql: str, args: tuple) -> dict | None:
        row = self.db.execute(sql, args).fetchone()
        return None if row is None else dict(row)

    def _rows(self, sql: str, session_id: int) -> list[dict]:
        return [dict(r) for r in self.db.execute(sql, (session_id,)).fetchall()]
