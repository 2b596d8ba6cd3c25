"""The malformed-input corpus: every case must be refused as one line with exit status 2.

Each ``test_*.py`` module of this package holds one family of bad inputs (protocols, forms,
analysis specs, data tables, stores, datasets, checkpoints, ids, CLI usage). A case runs the real
command in-process through :func:`hitl_study.cli.main`, so a traceback, a second line or another
exit status fails it. The closing figures of the corpus are the collected and passed counts of
``pytest tests/corpus``.
"""

from __future__ import annotations

import io
import sys
from dataclasses import dataclass

from hitl_study.cli import main

MAX_ECHO = 400  # an error line longer than this echoes too much of the input


@dataclass(frozen=True)
class Outcome:
    code: int
    out: str
    err: str


def run_cli(argv: list[str], capsys, *, stdin: str | None = None) -> Outcome:
    """Run ``hitl-study argv`` in this process and capture what it printed."""
    capsys.readouterr()
    saved = sys.stdin
    if stdin is not None:
        sys.stdin = io.StringIO(stdin)
    try:
        code = main([str(a) for a in argv])
    finally:
        sys.stdin = saved
    captured = capsys.readouterr()
    return Outcome(code, captured.out, captured.err)


def assert_refused(argv: list[str], capsys, *, mentions: tuple[str, ...] = (),
                   stdin: str | None = None) -> str:
    """Assert the command refuses its input as one line on stderr with exit status 2.

    Returns the error line, so that a case can check more about it.
    """
    outcome = run_cli(argv, capsys, stdin=stdin)
    lines = [line for line in outcome.err.splitlines() if line.strip()]
    assert outcome.code == 2, (outcome.code, outcome.err[-2000:])
    assert len(lines) == 1, outcome.err[-2000:]
    assert "Traceback" not in outcome.err + outcome.out
    assert len(lines[0]) <= MAX_ECHO, lines[0][:MAX_ECHO]
    for text in mentions:
        assert text in lines[0], (text, lines[0])
    return lines[0]
