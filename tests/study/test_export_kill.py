"""SIGKILL ``export`` at several points: the output is the previous complete export, or absent.

The kill points are exact: a subprocess runs the real ``hitl-study export`` and sends itself SIGKILL
right after the k-th file is written into the temporary directory, or between moving the old
export aside and moving the new one in. One more run is killed at a random moment.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hitl_study.cli import main
from hitl_study.study.protocol import load_protocol
from hitl_study.study.runner import run_session
from hitl_study.study.standin import StandInApparatus, StandInRespondent
from hitl_study.study.store import Store

ROOT = Path(__file__).resolve().parents[2]
# argv: KILL_AT DATA OUT. Every file written and every rename is one step; SIGKILL after step KILL_AT.
SCRIPT = """
import os, signal, sys
from tests.study.conftest import _register; _register()
import hitl_study.study.export as export
kill_at, steps = int(sys.argv[1]), [0]
def step():
    steps[0] += 1
    if steps[0] == kill_at:
        os.kill(os.getpid(), signal.SIGKILL)
write_csv, replace = export.write_csv, os.replace
def counted_write(frame, path):
    write_csv(frame, path); step()
def counted_replace(src, dst):
    replace(src, dst); step()
export.write_csv, os.replace = counted_write, counted_replace
from hitl_study.cli import main
sys.exit(main(["export", "--data", sys.argv[2], "--out", sys.argv[3]]))
"""
TABLE_WRITES = 6  # five tables and the data dictionary


def _export(kill_at: int, data: Path, out: Path) -> int:
    proc = subprocess.run([sys.executable, "-c", SCRIPT, str(kill_at), str(data), str(out)],
                          cwd=ROOT, capture_output=True, timeout=120)
    return proc.returncode


def _files(out: Path) -> dict[str, bytes] | None:
    """The output's files, byte for byte (None: there is no output)."""
    return None if not out.exists() else {p.name: p.read_bytes() for p in out.iterdir()}


def _without_export_time(files: dict[str, bytes] | None) -> dict[str, bytes] | None:
    """``files`` with provenance.json's ``exported_at`` left out: the rest of two complete
    exports of the same store are the same bytes."""
    if files is None:
        return None
    provenance = json.loads(files["provenance.json"])
    provenance.pop("exported_at")
    return {**files, "provenance.json": json.dumps(provenance, sort_keys=True).encode()}


def _add_participant(data: Path, protocol_file: Path, pid: str) -> None:
    with Store(data) as store:
        run_session(load_protocol(protocol_file), store, pid, StandInApparatus(),
                    StandInRespondent(), synthetic=True)


@pytest.fixture
def exports(protocol_file, tmp_path, capsys):
    """(data, out, previous, new): ``out`` holds the export of three participants (``previous``,
    its bytes); the store has a fourth since, so a complete export now gives ``new`` (without
    its export time)."""
    data, out = tmp_path / "data", tmp_path / "export"
    for pid in ("P01", "P02", "P03"):
        _add_participant(data, protocol_file, pid)
    assert main(["export", "--data", str(data), "--out", str(out)]) == 0
    previous = _files(out)
    _add_participant(data, protocol_file, "P04")
    assert main(["export", "--data", str(data), "--out", str(tmp_path / "expected")]) == 0
    new = _without_export_time(_files(tmp_path / "expected"))
    assert previous["trials.csv"].count(b"\n") == 1 + 3 * 12
    assert new["trials.csv"].count(b"\n") == 1 + 4 * 12
    return data, out, previous, new


def test_a_killed_export_leaves_the_previous_complete_export_or_none(exports, tmp_path):
    data, out, previous, new = exports
    # after the first table, after the last file, after the old export moved aside
    for kill_at in (1, TABLE_WRITES, TABLE_WRITES + 1):
        assert _export(kill_at, data, out) == -signal.SIGKILL
        assert _files(out) in (previous, None), kill_at  # untouched, byte for byte
    assert _export(0, data, out) == 0  # a complete run after the kills: clean, no leftovers
    assert _without_export_time(_files(out)) == new
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "data", "expected", "export", "protocol.yaml"]


def test_an_export_killed_at_a_random_moment_leaves_a_complete_export_or_none(exports):
    data, out, previous, new = exports
    rng = np.random.default_rng(5)
    for _ in range(2):
        proc = subprocess.Popen([sys.executable, "-c", SCRIPT, "0", str(data), str(out)],
                                cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(rng.uniform(0.6, 1.6))
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        files = _files(out)
        assert files in (previous, None) or _without_export_time(files) == new
    assert _export(0, data, out) == 0 and _without_export_time(_files(out)) == new
