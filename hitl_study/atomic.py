"""Atomic output directories: build a whole directory beside its target, then rename it into place.

A reader of ``target`` sees either the previous complete directory or the new complete one (or,
if the process is killed in the instant between the two renames, none), never a mix: no stale file
of an earlier run survives, and a killed run leaves its half-written files only in a hidden
``.NAME.tmp-*`` sibling.
"""

from __future__ import annotations

import os
import shutil
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from hitl_study.errors import UserInputError


def _sibling(target: Path, kind: str) -> Path:
    return target.parent / f".{target.name}.{kind}-{uuid.uuid4().hex[:12]}"


@contextmanager
def replace_dir_atomically(target: str | Path) -> Iterator[Path]:
    """Yield an empty temporary sibling of ``target``; on success, it replaces ``target``.

    Parameters
    ----------
    target : str or Path
        The directory to (re)write. Its parent is created; ``target`` itself may be absent or an
        existing directory (replaced as a whole). On an exception the temporary directory is
        removed and ``target`` is left as it was.

    Yields
    ------
    Path
        The temporary directory to write into (same file system as ``target``, so renames are
        atomic).

    Raises
    ------
    UserInputError
        ``target`` is a file, or its parent cannot be written.
    """
    target = Path(target)
    if target.exists() and not target.is_dir():
        raise UserInputError("exists and is not a directory", path=target)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        work = _sibling(target, "tmp")
        work.mkdir()
    except OSError as exc:
        raise UserInputError(f"cannot create the output directory ({exc.strerror or exc})",
                             path=target) from None
    try:
        yield work
        _swap_in(work, target)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise


def _swap_in(work: Path, target: Path) -> None:
    """Move ``work`` to ``target``: the old directory is renamed away first, then removed."""
    old = None
    if target.exists():
        old = _sibling(target, "old")
        os.rename(target, old)
    os.rename(work, target)
    _sync_dir(target.parent)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _sync_dir(directory: Path) -> None:
    """Make the renames durable (best effort: not every file system can fsync a directory)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
