"""Errors about user input (YAML files, CLI arguments, answers, data files).

Every such error is a :class:`UserInputError`: the CLI prints its one-line message and exits with
status 2, without a traceback. Code below the CLI raises it; it never calls ``sys.exit``. A
:class:`WorkerError` (units of work that raised on their workers) is one line too, exit status 1.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

#: Most characters of a value an error message echoes (a 10 MB value must not become the message).
ECHO_LIMIT = 120
# Caps of the key and of the whole message: a last guard for text built without :func:`echo`.
_KEY_LIMIT = 120
_MESSAGE_LIMIT = 300


def shorten(text: str, limit: int = ECHO_LIMIT) -> str:
    """``text`` cut to about ``limit`` characters, saying how long it was.

    Examples
    --------
    >>> shorten("abc")
    'abc'
    >>> shorten("x" * 1000, 10)
    'xxxxxxxxxx... (1000 characters)'
    """
    if len(text) <= limit:
        return text
    return f"{text[:limit]}... ({len(text)} characters)"


def echo(value: Any, limit: int = ECHO_LIMIT) -> str:
    """``repr(value)`` for an error message, at most about ``limit`` characters.

    Examples
    --------
    >>> echo("P01")
    "'P01'"
    >>> echo(list(range(100)), 12)
    '[0, 1, 2, 3,... (390 characters)'
    """
    if isinstance(value, str) and len(value) > limit:  # the repr of a huge string is never built
        return f"{value[:limit]!r}... ({len(value)} characters)"
    return shorten(repr(value), limit)


class UserInputError(Exception):
    """Bad input from a person or a file, reported as one line.

    Parameters
    ----------
    message : str
        What is wrong and what was expected.
    path : str or Path, optional
        The file the input came from.
    line : int, optional
        1-based line in ``path``.
    key : str, optional
        Dotted key path inside the file (``methods.0.controller``).
    """

    def __init__(
        self,
        message: str,
        *,
        path: str | Path | None = None,
        line: int | None = None,
        key: str | None = None,
    ) -> None:
        self.message = message
        self.path = None if path is None else str(path)
        self.line = line
        self.key = key
        super().__init__(self.one_line())

    def one_line(self) -> str:
        where = ""
        if self.path is not None:
            where = self.path if self.line is None else f"{self.path}:{self.line}"
        key = None if self.key is None else shorten(" ".join(self.key.split()), _KEY_LIMIT)
        parts = [p for p in (where, key) if p]
        prefix = ": ".join(parts)
        text = " ".join(self.message.split())
        if len(text) > _MESSAGE_LIMIT:  # keep the end too: it says what was expected
            text = f"{text[:_MESSAGE_LIMIT // 2]} ... {text[-_MESSAGE_LIMIT // 2:]}"
        return f"{prefix}: {text}" if prefix else text


class WorkerError(Exception):
    """Units of work that raised on their workers, after the others finished and were kept.

    Not bad input: the CLI prints its one line and exits with status 1
    (:mod:`hitl_study.workflows.failures`).
    """
