"""Provenance of an analysis: the data's own provenance.json, input hashes, spec and versions."""

from __future__ import annotations

import hashlib
import platform
from datetime import datetime, timezone
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from hitl_study.analysis.io import StudyTables
from hitl_study.analysis.spec import AnalysisSpec

PACKAGES = ("hitl_study", "numpy", "scipy", "pandas", "pingouin", "statsmodels", "matplotlib")


def package_versions(names: tuple[str, ...] = PACKAGES) -> dict:
    """Installed version of each package (``None`` when not installed)."""
    found = {}
    for name in names:
        try:
            found[name] = version(name)
        except PackageNotFoundError:
            found[name] = None
    return found


def analysis_provenance(tables: StudyTables, spec: AnalysisSpec, spec_path: str | Path | None) -> dict:
    """What the analysis ran on and with.

    Returns
    -------
    dict
        ``data`` (the export's provenance.json, or ``{}``), ``protocol_hash`` (from it, or None),
        ``inputs`` (file -> SHA-256), ``spec_path``, ``spec_sha256``, ``spec`` (the validated spec),
        ``versions`` (package -> version), ``python``, ``analysed_at`` (UTC ISO time).
    """
    data = tables.provenance or {}
    spec_sha = None
    if spec_path is not None and Path(spec_path).is_file():
        spec_sha = hashlib.sha256(Path(spec_path).read_bytes()).hexdigest()
    return {
        "data": data,
        "protocol_hash": data.get("protocol_hash"),
        "inputs": dict(tables.sources),
        "spec_path": None if spec_path is None else str(spec_path),
        "spec_sha256": spec_sha,
        "spec": spec.model_dump(mode="json"),
        "versions": package_versions(),
        "python": platform.python_version(),
        "analysed_at": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }
