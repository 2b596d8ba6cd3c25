"""Units of work that raise on their workers: the others run on, then one line says what failed.

A worker that raises (a bug, a killed process, a Ray node lost) must not throw away the work of
the others: with local worker processes or Ray tasks the driver keeps collecting, and keeps
committing, every unit that finishes, and only then reports the failed ones in one line. Their
tracebacks go to a file the line names. Failed units leave nothing behind, so the same command
run again runs them (resumable callers skip what was committed). Bad input found on a worker
(a :class:`~hitl_study.errors.UserInputError`) stays bad input: exit status 2. Anything else is a
:class:`~hitl_study.errors.WorkerError`, exit status 1 (docs/scale_out.md).
"""

from __future__ import annotations

import os
import tempfile
import time
import traceback
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from hitl_study.errors import UserInputError, WorkerError, shorten


class UnitFailures:
    """Failures gathered while the other units run on.

    Parameters
    ----------
    what : str
        What a unit is, plural (``sessions``, ``trials``), for the message.
    """

    def __init__(self, what: str) -> None:
        self.what = what
        self.failed: list[tuple[str, BaseException]] = []
        self._tracebacks: list[str] = []

    def add(self, label: str, error: BaseException) -> None:
        """Record that unit ``label`` raised ``error`` (a Ray error is unwrapped to its cause;
        the traceback kept is the wrapper's, which holds the worker's)."""
        self.failed.append((label, getattr(error, "cause", None) or error))
        self._tracebacks.append(f"{label}\n{''.join(traceback.format_exception(error))}")

    def raise_if_any(self, total: int, kept: str | None = None) -> None:
        """Raise one error for the failed units, if any.

        Parameters
        ----------
        total : int
            How many units ran.
        kept : str, optional
            What became of the others once finished (``committed``); None: nothing.

        Raises
        ------
        UserInputError
            The first failure was bad input found on its worker (its file and line kept).
        WorkerError
            Otherwise.
        """
        if not self.failed:
            return
        label, first = self.failed[0]
        count, others = len(self.failed), total - len(self.failed)
        where = "its worker" if count == 1 else "their workers"
        after = "" if kept is None else f" and {'was' if others == 1 else 'were'} {kept}"
        rest = (f"the {others} other{'s' if others != 1 else ''} finished{after}; run the same "
                f"command again to rerun {'it' if count == 1 else 'them'}")
        if isinstance(first, UserInputError):  # bad input: its own line, the file and key first
            raise UserInputError(f"{shorten(first.message, 120)} ({label}; {count} of {total} "
                                 f"{self.what} failed on {where}; {rest})", path=first.path,
                                 line=first.line, key=first.key) from None
        raise WorkerError(f"{count} of {total} {self.what} failed on {where} (first: {label}: "
                          f"{_describe(first)}); {rest}; tracebacks in "
                          f"{self._write_tracebacks()}") from None

    def _write_tracebacks(self) -> Path:
        """Every failure's traceback (the worker's own, where it came back) in one new file."""
        from hitl_study.atomic import write_text_atomic

        stamp = time.strftime("%Y%m%d-%H%M%S")
        handle, name = tempfile.mkstemp(prefix=f"hitl_study-failures-{stamp}-", suffix=".txt")
        os.close(handle)
        path = Path(name)
        write_text_atomic(path, "\n".join(self._tracebacks))
        return path


def _describe(error: BaseException) -> str:
    """``Type: message`` on one line."""
    return shorten(f"{type(error).__name__}: {' '.join(str(error).split())}", 160)


def unit_label(unit: dict) -> str:
    """A unit's scalar arguments, ``key=value`` (what a person needs to find the unit again)."""
    items = [f"{k}={v}" for k, v in unit.items() if isinstance(v, (str, int, float, bool))]
    return ", ".join(items[:4]) or "a unit"


def ray_results(refs: dict[Any, str], failures: UnitFailures,
                poll: Callable[[], None] = lambda: None) -> Iterator[tuple[Any, Any]]:
    """``(ref, result)`` for each Ray task as it finishes; a task that raised goes to ``failures``.

    ``poll`` runs between waits (at least every 0.2 s), to show progress the tasks report.
    """
    import ray

    pending = list(refs)
    while pending:
        done, pending = ray.wait(pending, num_returns=len(pending), timeout=0.2)
        for ref in done:
            try:
                result = ray.get(ref)
            except ray.exceptions.RayError as exc:  # the task raised, or its worker died
                failures.add(refs[ref], exc)
                continue
            yield ref, result
        poll()


def future_results(futures: dict[Any, str], failures: UnitFailures,
                   poll: Callable[[], None] = lambda: None) -> Iterator[tuple[Any, Any]]:
    """As :func:`ray_results`, for ``concurrent.futures`` futures of local worker processes."""
    pending = set(futures)
    while pending:
        done = [f for f in futures if f in pending and f.done()]  # in submission order
        for future in done:
            pending.discard(future)
            try:
                result = future.result()
            except Exception as exc:  # noqa: BLE001 (reported with the others at the end)
                failures.add(futures[future], exc)
                continue
            yield future, result
        poll()
        if pending:
            time.sleep(0.05 if done else 0.2)


__all__ = ["UnitFailures", "future_results", "ray_results", "unit_label"]
