"""``analyze`` replaces OUT as a whole: no stale files, and a killed run leaves the previous output.

The kill test runs the real command in a subprocess and sends SIGKILL at several points of the
writing phase (seen from outside as files appearing in the hidden temporary sibling): OUT is then
absent or byte-identical to the previous complete output, never a mix.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hitl_study.analysis.example import write_example_study
from tests.analysis.conftest import read_results, run_cli, write_spec

ROOT = Path(__file__).resolve().parents[2]


def _snapshot(directory: Path) -> dict[str, bytes]:
    return {str(p.relative_to(directory)): p.read_bytes()
            for p in sorted(directory.rglob("*")) if p.is_file()}


def _temps(out: Path) -> list[Path]:
    return sorted(out.parent.glob(f".{out.name}.tmp-*"))


def test_rerun_leaves_no_stale_figures(tmp_path):
    export = _small(tmp_path, "export", 3, 1)
    out = tmp_path / "out"
    assert run_cli("analyze", "--data", export, "--out", out, "--include-synthetic") == 0
    assert (out / "figures" / "completion_time_box.svg").exists()
    spec = write_spec(tmp_path / "spec.yaml", likert=None, figures={"boxplots": [], "bars": None,
                                                                     "radar": False})
    assert run_cli("analyze", "--data", export, "--spec", spec, "--out", out,
                   "--include-synthetic") == 0
    figures = out / "figures"
    assert not figures.exists() or not any(figures.iterdir())  # the earlier figures are gone
    assert read_results(out)["provenance"]["spec_path"] == str(spec)
    assert _temps(out) == [] and not list(tmp_path.glob(".out.old-*"))


def _ready(out: Path, stage: str) -> bool:
    temps = _temps(out)
    if not temps:
        return False
    temp = temps[-1]
    return {"temp-made": True,
            "results-written": (temp / "results.json").exists(),
            "figures-started": any((temp / "figures").glob("*.csv")),
            "report-written": (temp / "report.html").exists()}[stage]


def _analyze(export: Path, spec: Path, out: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen([sys.executable, "-m", "hitl_study", "analyze", "--data", str(export),
                             "--spec", str(spec), "--out", str(out), "--include-synthetic"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)


def _kill_at(proc: subprocess.Popen, out: Path, stage: str, timeout_s: float = 120) -> bool:
    """SIGKILL ``proc`` as soon as ``stage`` is seen; False if it finished first."""
    deadline = time.monotonic() + timeout_s
    while proc.poll() is None and time.monotonic() < deadline:
        if _ready(out, stage):
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait()
            return True
        time.sleep(0.001)
    proc.wait()
    return False


def _small(tmp_path: Path, name: str, n: int, seed: int) -> Path:
    return write_example_study(tmp_path / name, n_participants=n, seed=seed,
                               tasks=("unstack", "screwdriver"), n_trials=1)


def test_sigkill_leaves_previous_output_or_none(tmp_path):
    spec = write_spec(tmp_path / "spec.yaml", figures={"formats": ["svg"], "dpi": 30})
    before, after = _small(tmp_path, "a", 3, 1), _small(tmp_path, "b", 4, 2)
    out = tmp_path / "out"
    outcomes = []
    # a first run killed while writing leaves no OUT at all
    if _kill_at(_analyze(after, spec, out), out, "figures-started"):
        assert not out.exists()
        outcomes.append("none")
    assert run_cli("analyze", "--data", before, "--spec", spec, "--out", out,
                   "--include-synthetic") == 0
    expected = _snapshot(out)
    for stage in ("results-written", "report-written"):
        if _kill_at(_analyze(after, spec, out), out, stage):
            if out.exists():
                assert _snapshot(out) == expected, stage  # the previous output, byte for byte
                outcomes.append("previous")
            else:  # killed in the instant between the two renames: none, which is allowed
                outcomes.append("none")
                assert run_cli("analyze", "--data", before, "--spec", spec, "--out", out,
                               "--include-synthetic") == 0
                expected = _snapshot(out)
        else:  # finished before the stage was seen: then it is the new complete output
            assert read_results(out)["n_participants"] == 4
            expected = _snapshot(out)
    assert len(outcomes) >= 2, outcomes  # the writing phase is long enough to be caught
    # a complete run afterwards removes what the killed runs left behind
    assert run_cli("analyze", "--data", after, "--spec", spec, "--out", out,
                   "--include-synthetic") == 0
    assert read_results(out)["n_participants"] == 4 and _temps(out) == []
