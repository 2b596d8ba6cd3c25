"""``hitl-study simulate``: killed with SIGKILL mid-session, resumed, then exported."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd

from hitl_study.study.store import Store

ROOT = Path(__file__).resolve().parents[2]
CLI = [sys.executable, "-m", "hitl_study"]
PROTOCOL_TEXT = """\
study: simulate_cli_test
methods: [{controller: cartesian}, {controller: point_and_go}]
tasks: [{task: screwdriver}, {task: shape_match}]
trials_per_block: 1
familiarization_s: 0
trial_timeout_s: 120
forms:
  after_block: [likert_teleop, {form: nasa_tlx, options: {weighted: false}}]
"""


def _completed(db: Path) -> list[tuple]:
    if not db.exists():
        return []
    with Store.existing(db.parent) as store:
        return [(t["id"], t["block_id"], t["trial"], t["completion_time_s"], t["ended_at"])
                for t in store.trial_rows(status="completed")]


def test_simulate_survives_sigkill_and_exports(tmp_path):
    PROTOCOL = tmp_path / "protocol.yaml"
    PROTOCOL.write_text(PROTOCOL_TEXT)
    data = tmp_path / "study"
    db = data / "study.sqlite"
    proc = subprocess.Popen([*CLI, "simulate", str(PROTOCOL), "--participants", "1", "--data",
                             str(data)], cwd=ROOT, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 150
        while len(_completed(db)) < 1 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.5)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the session's own process group
        proc.wait()
    before = _completed(db)
    assert 1 <= len(before) < 4, "kill the session between its first and last trial"

    done = subprocess.run([*CLI, "simulate", str(PROTOCOL), "--participants", "2", "--data",
                           str(data), "--jobs", "2"], cwd=ROOT, capture_output=True, text=True,
                          timeout=400)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "S01: completed (resumed)" in done.stderr
    after = _completed(db)
    assert after[:len(before)] == before  # finished trials kept as they were, none redone
    assert len(after) == 8  # 2 participants x 2 methods x 2 tasks x 1 trial

    exported = subprocess.run([*CLI, "export", "--data", str(data)], cwd=ROOT,
                              capture_output=True, text=True, timeout=120)
    assert exported.returncode == 0, exported.stderr
    trials = pd.read_csv(data / "export" / "trials.csv")
    assert len(trials) == 8 and set(trials["participant"]) == {"S01", "S02"}
    assert trials["synthetic"].eq(1).all()
    assert (trials["mode_switches"] > 0).all()
    answers = pd.read_csv(data / "export" / "answers.csv")
    assert len(answers) > 0


def test_validate_participants_refuses_an_unknown_name_before_any_trial(tmp_path):
    """One line, exit 2, and no rows file: the names are checked before the first trial."""
    out = tmp_path / "rows.json"
    result = subprocess.run([sys.executable, "-m", "hitl_study", "validate-participants", "--seeds", "1",
                             "--methods", "cartesian,nope", "--out", str(out)],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: unknown controller 'nope' (known: cartesian,")
    assert "simulated trials" not in result.stdout and not out.exists()


def test_validate_participants_refuses_a_negative_familiarization(tmp_path):
    out = tmp_path / "rows.json"
    result = subprocess.run([*CLI, "validate-participants", "--seeds", "1", "--familiarization", "-5",
                             "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "--familiarization" in lines[0] and "-5" in lines[0], lines
    assert not out.exists()
