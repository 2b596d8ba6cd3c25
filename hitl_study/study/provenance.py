"""Provenance of a session: what ran, from which files, with which software."""

from __future__ import annotations

import platform
import subprocess
import sys
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from hitl_study import __version__

# Packages whose versions can change a result.
TRACKED_PACKAGES = ("numpy", "scipy", "pandas", "pingouin", "pybullet", "torch", "diffusers")


def package_versions() -> dict[str, str]:
    versions = {}
    for name in TRACKED_PACKAGES:
        try:
            versions[name] = version(name)
        except PackageNotFoundError:
            continue
    return versions


def git_commit(path: Path) -> str | None:
    """The commit of the checkout holding ``path`` (with ``-dirty`` when modified), if any."""
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=path, capture_output=True, text=True, timeout=5
        )
        if commit.returncode != 0:
            return None
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=path, capture_output=True, text=True, timeout=5,
        )
        return commit.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


def session_provenance(loaded, *, counterbalance_row: int, slot: int, seed: int) -> dict:
    """The provenance record stored with a new session.

    Returns
    -------
    dict
        Keys ``hitl_study_version``, ``protocol_path``, ``protocol_sha256``, ``counterbalance_row``,
        ``slot``, ``seed``, ``git_commit``, ``python``, ``platform``, ``packages``.
    """
    return {
        "hitl_study_version": __version__,
        "protocol_path": str(loaded.path),
        "protocol_sha256": loaded.sha256,
        "counterbalance_row": counterbalance_row,
        "slot": slot,
        "seed": seed,
        "git_commit": git_commit(Path(__file__).resolve().parent),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "packages": package_versions(),
    }
