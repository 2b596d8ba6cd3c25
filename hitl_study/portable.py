"""Paths fit to share: relative to the data directory or the repository, never absolute.

Provenance files travel with papers and data sets; an absolute path would reveal user names and
directory layouts and mean nothing on another machine. A path under one of the given roots (then
the repository) is kept relative to it; any other keeps only its file name (a SHA-256 recorded
beside it still identifies the file).
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import hitl_study

REPOSITORY = Path(hitl_study.__file__).resolve().parents[1]


def portable_path(path: str | Path, roots: Sequence[Path] = ()) -> str:
    """``path`` relative to the first of ``roots`` (then the repository) that holds it.

    A relative path is kept; an absolute one under no root keeps only its file name.
    """
    path = Path(path)
    if not path.is_absolute():
        return path.as_posix()
    for root in (*roots, REPOSITORY):
        # as given first (a symlinked policies/ stays policies/), then with links resolved
        for inside, base in ((Path(os.path.abspath(path)), Path(os.path.abspath(root))),
                             (path.resolve(), Path(root).resolve())):
            if inside.is_relative_to(base):
                return inside.relative_to(base).as_posix()
    return path.name


# An absolute POSIX path at the start of a string or after a space ("expected /home/x/p.pt; ...").
_EMBEDDED_PATH = re.compile(r"(?:(?<=\s)|^)/[^\s;,'\"()]+")


def without_absolute_paths(value: Any, roots: Sequence[Path] = ()) -> Any:
    """A copy of a JSON-like ``value`` whose absolute paths (whole or inside a text) are made
    portable (:func:`portable_path`)."""
    if isinstance(value, dict):
        return {k: without_absolute_paths(v, roots) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [without_absolute_paths(v, roots) for v in value]
    if isinstance(value, str):
        return _EMBEDDED_PATH.sub(lambda m: portable_path(m.group(0), roots), value)
    return value
