"""Errors about user input (YAML files, CLI arguments, answers, data files).

Every such error is a :class:`UserInputError`: the CLI prints its one-line message and exits with
status 2, without a traceback. Code below the CLI raises it; it never calls ``sys.exit``.
"""

from __future__ import annotations

from pathlib import Path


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
        parts = [p for p in (where, self.key) if p]
        prefix = ": ".join(parts)
        text = " ".join(self.message.split())
        return f"{prefix}: {text}" if prefix else text
