"""Shared fixtures: a seeded example export analysed once, and writers for CSV/YAML inputs."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
import yaml

from hitl_study.analysis.example import write_example_study
from hitl_study.cli import main


def write_spec(path: Path, **fields) -> Path:
    """Write an analysis spec YAML with ``fields`` (defaults fill the rest)."""
    path.write_text(yaml.safe_dump(fields, sort_keys=False), encoding="utf-8")
    return path


def run_cli(*args: str) -> int:
    """Run ``hitl-study`` in-process (the console entry point) and return its exit status."""
    return main([str(a) for a in args])


def read_results(out: Path) -> dict:
    return json.loads((out / "results.json").read_text(encoding="utf-8"))


@pytest.fixture(scope="session")
def example_export(tmp_path_factory) -> Path:
    """A 12-participant example export (3 methods x 3 tasks x 3 trials = 324 trials)."""
    return write_example_study(tmp_path_factory.mktemp("export"), n_participants=12, seed=0)


@pytest.fixture(scope="session")
def example_out(example_export, tmp_path_factory) -> Path:
    """The example export analysed through the CLI with the shipped spec."""
    out = tmp_path_factory.mktemp("out")
    spec = Path(__file__).resolve().parents[2] / "analysis" / "user_study.yaml"
    assert run_cli("analyze", "--data", example_export, "--spec", spec, "--out", out,
                   "--include-synthetic") == 0
    return out


@pytest.fixture(scope="session")
def example_tables(example_export) -> dict[str, pd.DataFrame]:
    return {name: pd.read_csv(example_export / f"{name}.csv") for name in ("trials", "scores")}
