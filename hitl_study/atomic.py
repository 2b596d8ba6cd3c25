"""Atomic output directories: a reader sees the previous complete output, the new one, or none.

A command that writes several files (``export``, ``analyze``) writes them into a temporary
sibling directory and renames it into place when every file is written. A killed run leaves the
previous output (or, in the instant between the two renames, none) and a hidden temporary
sibling that the next run removes; never a half-written directory under the target's name, and
never stale files of an earlier run beside new ones.

The target is replaced as a whole, so it must be a directory this toolkit wrote: one holding
:data:`MARKER` (or, for outputs written before the marker existed, one of ``legacy_markers``), or
an empty one. Anything else is refused, so ``--out .`` can never delete a user's files.
"""

from __future__ import annotations

import errno
import os
import shutil
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from hitl_study.errors import UserInputError

MARKER = ".hitl-study-output"  # written into every directory made here
_TEMP_TAG, _OLD_TAG = "tmp", "old"


def _sibling_prefix(target: Path, tag: str) -> str:
    return f".{target.name}.{tag}-"


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, someone else's
        return True
    return True


def _remove_leftovers(target: Path) -> None:
    """Remove temporary siblings left by killed runs (their pid, in the name, is gone)."""
    for tag in (_TEMP_TAG, _OLD_TAG):
        prefix = _sibling_prefix(target, tag)
        for path in target.parent.glob(f"{prefix}*"):
            pid = path.name[len(prefix):].split("-", 1)[0]
            if pid.isdigit() and not _pid_alive(int(pid)) and path.is_dir():
                shutil.rmtree(path, ignore_errors=True)


def check_replaceable(target: Path, legacy_markers: Sequence[str] = ()) -> None:
    """Raise ``UserInputError`` unless ``target`` is absent, empty, or an output made here."""
    if not target.exists() and not target.is_symlink():
        return
    if target.is_symlink() or not target.is_dir():
        raise UserInputError("exists and is not a directory; expected an output directory",
                             path=target)
    names = {p.name for p in target.iterdir()}
    if names and not names & {MARKER, *legacy_markers}:
        raise UserInputError(
            "holds files that hitl-study did not write; choose a new or empty output directory",
            path=target)


def _os_error(exc: OSError, path: Path) -> UserInputError:
    reason = exc.strerror or errno.errorcode.get(exc.errno or 0, str(exc))
    return UserInputError(f"cannot write the output directory: {reason}", path=path)


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _make_parent_and_temp(target: Path) -> Path:
    if target.parent.exists() and not target.parent.is_dir():
        raise UserInputError("is not a directory; expected the output's parent directory",
                             path=target.parent)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        _remove_leftovers(target)
        return Path(tempfile.mkdtemp(prefix=f"{_sibling_prefix(target, _TEMP_TAG)}{os.getpid()}-",
                                     dir=target.parent))
    except NotADirectoryError:
        raise UserInputError("a parent of the output directory is a file", path=target) from None
    except OSError as exc:
        raise _os_error(exc, target.parent) from None


def _swap_into_place(temp: Path, target: Path) -> None:
    """Rename ``temp`` to ``target``; a previous ``target`` is moved aside first, then removed."""
    old = None
    if target.exists():
        old = Path(tempfile.mkdtemp(prefix=f"{_sibling_prefix(target, _OLD_TAG)}{os.getpid()}-",
                                    dir=target.parent))
        os.replace(target, old / target.name)
    os.replace(temp, target)
    _fsync_dir(target.parent)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


@contextmanager
def replace_dir_atomically(target: str | Path, *,
                           legacy_markers: Sequence[str] = ()) -> Iterator[Path]:
    """Yield an empty temporary directory that replaces ``target`` when the block succeeds.

    Parameters
    ----------
    target : str or Path
        The output directory. Its parents are created. It must be absent, empty, or a
        directory made by this function (holding :data:`MARKER`).
    legacy_markers : sequence of str
        File names that also mark ``target`` as an earlier output of the caller (outputs from
        before the marker existed).

    Yields
    ------
    Path
        The temporary directory (a hidden sibling of ``target``) to write every file into.

    Raises
    ------
    UserInputError
        ``target`` is a file or holds foreign files; a parent is a file; the parent cannot be
        written (read-only, full). Raised before anything is written.

    Notes
    -----
    If the block raises, the temporary directory is removed and ``target`` is untouched.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "export"
    >>> with replace_dir_atomically(out) as tmp:
    ...     _ = (tmp / "trials.csv").write_text("a,b\\n")
    >>> sorted(p.name for p in out.iterdir())
    ['.hitl-study-output', 'trials.csv']
    """
    target = Path(target)
    check_replaceable(target, legacy_markers)
    temp = _make_parent_and_temp(target)
    try:
        (temp / MARKER).write_text("written by hitl-study; the directory is replaced as a whole\n")
        yield temp
        _swap_into_place(temp, target)
    except OSError as exc:
        shutil.rmtree(temp, ignore_errors=True)
        raise _os_error(exc, target) from None
    except BaseException:
        shutil.rmtree(temp, ignore_errors=True)
        raise
