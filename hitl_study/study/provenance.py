"""Provenance of a session: what ran, from which files, with which software.

Paths are recorded relative to the study's data directory or the repository, never absolute
(:mod:`hitl_study.portable`).
"""

from __future__ import annotations

import hashlib
import platform
import subprocess
import sys
from collections.abc import Sequence
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

from hitl_study import __version__
from hitl_study.errors import UserInputError
from hitl_study.portable import portable_path, without_absolute_paths
from hitl_study.registry import controller_config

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


def file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for chunk in iter(lambda: handle.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def checkpoint_record(path: Path, training: dict, roots: Sequence[Path] = ()) -> dict:
    """Path, SHA-256 and training provenance (demos, steps, seed ...) of a policy checkpoint.

    Parameters
    ----------
    path : Path
        The checkpoint file.
    training : dict
        What the file says of its training (:meth:`CheckpointFiles.training
        <hitl_study.study.apparatus.CheckpointFiles.training>`: the study core reads no
        checkpoints itself).
    roots : sequence of Path
        Directories that paths are recorded relative to.
    """
    return {"path": portable_path(path, roots), "sha256": file_sha256(path),
            "training": without_absolute_paths(training, roots)}


def _checkpoint_entry(request: Any, checkpoints: Any, roots: Sequence[Path]) -> dict:
    if checkpoints is None:
        return {"path": None, "missing": "not looked up (this apparatus loads no files)"}
    try:
        path = checkpoints.locate(request)
    except UserInputError as exc:
        return {"path": None, "missing": without_absolute_paths(exc.message, roots)}
    return checkpoint_record(path, checkpoints.training(path), roots)


def method_provenance(protocol, roots: Sequence[Path] = (), checkpoints: Any = None) -> list[dict]:
    """Each method's controller, resolved config and, per task, the checkpoint it loads.

    Parameters
    ----------
    protocol : Protocol
    roots : sequence of Path
        Directories that paths are recorded relative to.
    checkpoints : CheckpointFiles, optional
        Finds the files (:class:`~hitl_study.study.apparatus.CheckpointFiles`).

    Returns
    -------
    list of dict
        Keys ``method``, ``controller``, ``params`` (every config field, defaults filled in),
        ``checkpoints`` (task -> :func:`checkpoint_record`, or ``{"path": None, "missing":
        message}`` where the file is not there yet; empty for controllers without one).
    """
    records = []
    for method in protocol.methods:
        controller_type, config = controller_config(method.controller, method.params)
        files = {}
        for task in protocol.tasks:
            request = controller_type.checkpoint_request(config, task.task)
            if request is not None:
                files[task.id] = _checkpoint_entry(request, checkpoints, roots)
        records.append({"method": method.id, "controller": method.controller,
                        "params": without_absolute_paths(config.as_dict(), roots),
                        "checkpoints": files})
    return records


def session_provenance(loaded, *, counterbalance_row: int, slot: int, seed: int,
                       data_dir: Path | None = None, checkpoints: Any = None) -> dict:
    """The provenance record stored with a new session.

    Parameters
    ----------
    loaded : LoadedProtocol
    counterbalance_row, slot, seed : int
    data_dir : Path, optional
        The study's data directory: paths under it are recorded relative to it.
    checkpoints : CheckpointFiles, optional
        Finds the files the controllers load (see :func:`method_provenance`).

    Returns
    -------
    dict
        Keys ``hitl_study_version``, ``protocol_path``, ``protocol_sha256``, ``counterbalance_row``,
        ``slot``, ``seed``, ``methods`` (:func:`method_provenance`), ``git_commit``, ``python``,
        ``platform``, ``packages``. No absolute paths.
    """
    roots = () if data_dir is None else (Path(data_dir),)
    return {
        "hitl_study_version": __version__,
        "protocol_path": portable_path(loaded.path, roots),
        "protocol_sha256": loaded.sha256,
        "counterbalance_row": counterbalance_row,
        "slot": slot,
        "seed": seed,
        "methods": method_provenance(loaded.protocol, roots, checkpoints),
        "git_commit": git_commit(Path(__file__).resolve().parent),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "packages": package_versions(),
    }
