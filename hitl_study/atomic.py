"""Atomic output directories: a reader sees the previous complete output, the new one, or none.

A command that writes several files (``export``, ``analyze``) writes them into a temporary
sibling directory and renames it into place when every file is written. A killed run leaves the
previous output (or, in the instant between the two renames, none) and a hidden temporary
sibling that the next run removes; never a half-written directory under the target's name, and
never stale files of an earlier run beside new ones.

The target is replaced as a whole, so it must be a directory this toolkit wrote: one holding
:data:`MARKER` (or, for outputs written before the marker existed, one of ``legacy_markers``), or
an empty one. Anything else is refused, so ``--out .`` can never delete a user's files.

:func:`check_output_dir`, :func:`check_output_file` and :func:`check_replaceable` let a command
refuse an output in the way (a file where a directory is due, a directory where a file is) with
one line before any slow work. :func:`scratch_dir` is a temporary working directory that a
killed run's successor removes in the same way.
"""

from __future__ import annotations

import errno
import json
import os
import secrets
import shutil
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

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


def _remove_dead_runs(parent: Path, prefix: str) -> None:
    """Remove the directories ``parent/{prefix}{pid}-*`` whose process is gone (killed runs)."""
    for path in parent.glob(f"{prefix}*"):
        pid = path.name[len(prefix):].split("-", 1)[0]
        if pid.isdigit() and not _pid_alive(int(pid)) and path.is_dir():
            shutil.rmtree(path, ignore_errors=True)


def _remove_leftovers(target: Path) -> None:
    """Remove temporary siblings left by killed runs (their pid, in the name, is gone)."""
    for tag in (_TEMP_TAG, _OLD_TAG):
        _remove_dead_runs(target.parent, _sibling_prefix(target, tag))


def check_output_dir(path: str | Path) -> None:
    """Refuse (``UserInputError``) an output directory that is a file, lies inside a file, or
    cannot be written (the directory, or the nearest of its parents that exists).

    Commands call it on their directory options before any work, so that a long run never
    ends in a traceback at its first write.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise UserInputError("is a file; expected a directory", path=path)
    if path.is_dir():
        _check_writable(path, path)
    else:
        _check_parents(path)


def _check_parents(path: Path) -> None:
    """Refuse ``path`` if the nearest of its parents that exists is a file or cannot be written."""
    for existing in path.parents:
        if existing.exists():
            if not existing.is_dir():
                raise UserInputError(f"is a file, so it cannot hold {path}", path=existing)
            _check_writable(existing, path)
            return


def _check_writable(directory: Path, path: Path) -> None:
    """Make and remove an empty directory in ``directory``: the one test that a read-only
    mount, a pseudo file system (``/proc``) or missing rights all fail, root or not."""
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".hitl-study-probe-", dir=directory))
    except OSError as exc:
        reason = exc.strerror or errno.errorcode.get(exc.errno or 0, str(exc))
        problem = "is not writable" if directory == path else f"cannot create it in {directory}"
        raise UserInputError(f"{problem} ({reason})", path=path) from None


def check_output_file(path: str | Path, what: str = "a file") -> None:
    """Refuse (``UserInputError``) an output file that is a directory or lies inside a file."""
    path = Path(path)
    if path.is_dir():
        raise UserInputError(f"is a directory; expected {what}", path=path)
    _check_parents(path)


def check_replaceable(target: str | Path, legacy_markers: Sequence[str] = ()) -> None:
    """Raise ``UserInputError`` unless :func:`replace_dir_atomically` may replace ``target``.

    It may if ``target`` is absent (and no parent is a file), empty, or an output made here,
    writable, and neither the current directory nor one holding it. Callers may check early,
    before slow work; :func:`replace_dir_atomically` checks again.
    """
    target = Path(os.path.abspath(target))
    if target == Path.cwd() or target in Path.cwd().parents:
        raise UserInputError("is the current directory or holds it; choose an output directory "
                             "below it", path=target)
    try:
        _check_target(target, legacy_markers)
    except OSError as exc:  # a name too long, a loop of links ...
        raise _os_error(exc, target) from None


def _check_target(target: Path, legacy_markers: Sequence[str]) -> None:
    if not target.exists() and not target.is_symlink():
        check_output_dir(target)
        return
    if target.is_symlink() or not target.is_dir():
        raise UserInputError("exists and is not a directory; expected an output directory",
                             path=target)
    names = {p.name for p in target.iterdir()}
    if names and not names & {MARKER, *legacy_markers}:
        raise UserInputError(
            "holds files that hitl-study did not write; choose a new or empty output directory",
            path=target)
    if not os.access(target, os.W_OK | os.X_OK):  # its files could not be removed after the swap
        raise UserInputError("cannot replace the output directory: Permission denied "
                             "(it is read-only)", path=target)
    _check_writable(target.parent, target)  # the new output is made beside it, then renamed


def _os_error(exc: OSError, path: Path) -> UserInputError:
    reason = exc.strerror or errno.errorcode.get(exc.errno or 0, str(exc))
    return UserInputError(f"cannot write the output directory: {reason}", path=path)


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_tree(path: Path) -> None:
    """Flush every file and folder below ``path`` to disk: after a power cut the renamed
    directory holds the files' bytes, not empty files."""
    for file in path.rglob("*"):
        if not file.is_symlink():
            _fsync(file)
    _fsync(path)


def _make_parent_and_temp(target: Path) -> Path:
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        _remove_leftovers(target)
        temp = Path(tempfile.mkdtemp(prefix=f"{_sibling_prefix(target, _TEMP_TAG)}{os.getpid()}-",
                                     dir=target.parent))
        temp.chmod(0o777 & ~_umask())  # mkdtemp's 0o700 would hide the output from the lab
        return temp
    except NotADirectoryError:
        raise UserInputError("a parent of the output directory is a file", path=target) from None
    except OSError as exc:
        raise _os_error(exc, target.parent) from None


def _swap_into_place(temp: Path, target: Path) -> None:
    """Rename ``temp`` to ``target``; a previous ``target`` is moved aside first, then removed."""
    _fsync_tree(temp)
    old = None
    if target.exists():  # aside under a hidden name in the same parent: a rename, nothing copied
        old = target.parent / (f"{_sibling_prefix(target, _OLD_TAG)}{os.getpid()}-"
                               f"{secrets.token_hex(4)}")
        os.replace(target, old)
    os.replace(temp, target)
    _fsync(target.parent)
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
    target = Path(os.path.abspath(target))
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


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to a temporary file beside ``path``, fsync it, then rename it over ``path``
    (a killed writer leaves the previous file or none)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes it 0600; a plain file's mode instead
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_text_atomic(path: Path, text: str) -> None:
    """Write UTF-8 ``text`` as :func:`write_bytes_atomic` does."""
    write_bytes_atomic(path, text.encode("utf-8"))


def write_json_atomic(path: Path, document: Any) -> None:
    """Write JSON (indented, a final newline) as :func:`write_text_atomic` does."""
    write_text_atomic(path, json.dumps(document, indent=2) + "\n")


@contextmanager
def scratch_dir(prefix: str) -> Iterator[Path]:
    """Yield a new directory under the system's temporary folder, removed when the block ends.

    Its name is ``prefix``, this process's id, a hyphen and random characters. A run killed
    too hard to clean up (``kill -9``, a power cut) leaves its directory behind; the next run
    with the same ``prefix`` removes it, as :func:`replace_dir_atomically` removes its hidden
    siblings.
    """
    parent = Path(tempfile.gettempdir())
    _remove_dead_runs(parent, prefix)
    path = Path(tempfile.mkdtemp(prefix=f"{prefix}{os.getpid()}-", dir=parent))
    try:
        yield path
    finally:
        shutil.rmtree(path, ignore_errors=True)
