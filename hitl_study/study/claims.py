"""Which process runs which participant: an OS lock per participant, held while its store is open.

Two processes running the same participant at once would interleave that participant's trials.
The first to claim the id holds an exclusive ``flock`` on ``locks/<hash>.lock`` in the data
directory; a second is refused with one line naming the holder's process id. The operating system
drops the lock when the holder exits, however it exits (``kill -9`` included), so a crashed
session never blocks its own resume.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
from pathlib import Path

from hitl_study.errors import UserInputError

LOCK_DIR = "locks"


class ParticipantClaim:
    """An exclusive claim on one participant id of one data directory.

    Parameters
    ----------
    data_dir : Path
    participant : str

    Raises
    ------
    UserInputError
        Another process (or another open store of this process) holds the id.
    """

    def __init__(self, data_dir: Path, participant: str) -> None:
        folder = data_dir / LOCK_DIR
        # hashed: the file name stays short and safe whatever the id holds
        name = hashlib.sha256(participant.encode()).hexdigest()[:24]
        self.path = folder / f"{name}.lock"
        try:
            folder.mkdir(exist_ok=True)
            self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise UserInputError(f"cannot create a lock file ({exc.strerror})", path=self.path) from None
        try:
            fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(self._fd, 32, 0).decode(errors="replace").strip() or "?"
            os.close(self._fd)
            raise UserInputError(
                f"participant {participant!r} is being run by another process (pid {holder}): "
                "wait for it to end, or stop it and pass --resume") from None
        os.ftruncate(self._fd, 0)
        os.pwrite(self._fd, str(os.getpid()).encode(), 0)

    def release(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)  # closing drops the lock; the file stays for the next claim
            self._fd = -1
