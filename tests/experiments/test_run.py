"""``hitl-study experiment run`` end to end on a tiny spec: outputs, resuming after SIGKILL, Ray.

One uninterrupted local run (module fixture, ~30 s) is the reference the other runs must equal:
the same seeds give the same rows, whatever kills the run or wherever its jobs run.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from hitl_study import constants as C
from hitl_study.experiments.store import ExperimentStore

ROOT = Path(__file__).resolve().parents[2]
TINY = Path(__file__).with_name("tiny.yaml")


def _command(spec: Path, out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "hitl_study", "experiment", "run", str(spec), "--out", str(out),
            *extra]


def _env() -> dict:
    return {**os.environ, "PYTHONPATH": str(ROOT)}


def _run(spec: Path, out: Path, *extra: str) -> subprocess.CompletedProcess:
    done = subprocess.run(_command(spec, out, *extra), cwd=ROOT, env=_env(), capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    return done


def _rows(out: Path) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """Trials, queries and policies, less what depends on the machine and the moment (a
    checkpoint file records its training time, so its SHA-256 differs from run to run)."""
    with ExperimentStore(out, create=False) as store:
        trials = store.trials().drop(columns=list(C.WALL_CLOCK_COLUMNS))
        policies = store.policies()[[C.POLICY_ID, C.METHOD, C.N_DEMOS, "steps", "final_loss"]]
        return trials, store.queries(), policies


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> tuple[Path, subprocess.CompletedProcess]:
    out = tmp_path_factory.mktemp("experiment") / "tiny"
    return out, _run(TINY, out)


def test_a_tiny_spec_writes_every_output_and_the_table_has_its_shape(reference):
    out, done = reference
    assert {p.name for p in out.iterdir()} >= {"results.sqlite", "spec.yaml", "demos", "policies",
                                               "report"}
    assert (out / "spec.yaml").read_text() == TINY.read_text()
    assert (out / "demos" / "pour" / "demos.zarr").is_dir()
    for method in ("hitl_d", "hitl_hgd"):
        assert (out / "policies" / "pour" / f"{method}_n1" / "policy.pt").is_file()
    report = out / "report"
    expected = {"success.csv", "paired_tests.csv", "trials.csv", "queries.csv",
                "object_invariance.csv", "orientation_by_phase.csv", "orientation_by_progress.csv",
                "orientation_structure.csv", "success_pour.csv", "success_pour.png",
                "orientation.csv", "orientation.png", "report.html"}
    assert expected <= {p.name for p in report.iterdir()}
    success = pd.read_csv(report / "success.csv")
    # 1 task x 2 methods x 1 count x 2 regions, one layout each
    assert success.shape == (4, 9)
    assert list(success.columns) == [C.TRAIN_TASK, C.METHOD, C.N_DEMOS, C.REGION, C.TRIALS,
                                     C.SUCCESSES, C.SUCCESS_RATE, C.CI_LOW, C.CI_HIGH]
    assert set(zip(success[C.METHOD], success[C.REGION])) == {
        (m, r) for m in ("hitl_d", "hitl_hgd") for r in ("id", "ood")}
    assert (success[C.TRIALS] == 1).all()
    assert ((success[C.CI_LOW] <= success[C.SUCCESS_RATE])
            & (success[C.SUCCESS_RATE] <= success[C.CI_HIGH])).all()
    paired = pd.read_csv(report / "paired_tests.csv")
    assert len(paired) == 2 and (paired["pairs"] == 1).all()
    trials, queries, _ = _rows(out)
    assert len(trials) == 4
    assert set(trials[C.LAYOUT_SEED]) == {0} and set(trials[C.REGION]) == {"id", "ood"}
    # a failed trial names its reason; timed trials end at the spec's timeout
    assert trials.loc[~trials[C.SUCCESS], C.FAILURE_REASON].notna().all()
    assert (trials[C.COMPLETION_TIME_S] <= 4.0).all()
    # 4 s at 3 queries per second: the policy was queried about 12 times per trial
    assert (trials[C.QUERIES] >= 10).all()
    assert queries.groupby(C.TRIAL_ID).size().to_dict() == dict(zip(trials[C.TRIAL_ID],
                                                                    trials[C.QUERIES]))
    assert (trials[C.ORIENT_MAX_DEG] >= trials[C.ORIENT_MEAN_DEG]).all()
    # phases are numbered in the order the evaluator reaches them: the first is 0
    assert (queries.groupby(C.TRIAL_ID)[C.PHASE_INDEX].min() == 0).all()
    assert queries[C.ERROR_DEG].dropna().between(0.0, 180.0).all()
    html = (report / "report.html").read_text()
    assert "data:image/png;base64," in html and "Success rate" in html


def test_a_rerun_skips_every_finished_job(reference):
    out, _ = reference
    before = _rows(out)
    done = _run(TINY, out, "--no-report")
    assert "evaluation trials: 4 jobs, 4 done before, 0 to run" in done.stderr
    assert "training: 2 jobs, 2 done before, 0 to run" in done.stderr
    after = _rows(out)
    for a, b in zip(before, after):
        pd.testing.assert_frame_equal(a, b)


def _trials_committed(out: Path) -> int:
    if not (out / "results.sqlite").is_file():
        return 0
    try:
        with ExperimentStore(out, create=False) as store:
            return len(store.trials())
    except Exception:  # the schema not created yet
        return 0


def test_sigkill_after_the_first_trial_then_rerun_gives_the_same_rows(reference, tmp_path):
    out = tmp_path / "killed"
    proc = subprocess.Popen(_command(TINY, out, "--no-report"), cwd=ROOT, env=_env(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 300
    while _trials_committed(out) == 0 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    committed = _trials_committed(out)
    assert 1 <= committed < 4, f"killed with {committed} trials committed"
    done = _run(TINY, out, "--no-report")
    assert f"evaluation trials: 4 jobs, {committed} done before, {4 - committed} to run" in done.stderr
    for a, b in zip(_rows(reference[0]), _rows(out)):
        pd.testing.assert_frame_equal(a, b)


def test_ray_gives_the_same_rows_as_local_processes(reference, tmp_path):
    pytest.importorskip("ray")
    out = tmp_path / "ray"
    _run(TINY, out, "--backend", "ray", "--jobs", "2", "--no-report")
    for a, b in zip(_rows(reference[0]), _rows(out)):
        pd.testing.assert_frame_equal(a, b)


def test_a_directory_of_another_spec_is_refused(reference, tmp_path):
    other = tmp_path / "other.yaml"
    other.write_text(TINY.read_text().replace("experiment: tiny", "experiment: other"))
    done = subprocess.run(_command(other, reference[0]), cwd=ROOT, env=_env(),
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        f"error: {reference[0]}: holds results of another spec (experiment 'tiny', not 'other' "
        "as given now); use a new --out"]
    assert len(_rows(reference[0])[0]) == 4  # untouched
