"""The calibration report: statistics from trial rows, written beside the published figures."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hitl_study.workflows.calibration import (
    PUBLISHED_FIGURES,
    ALL_TASKS,
    cv_interval,
    pooled_switch_share,
    share_interval,
    task_method_stats,
    write_report,
)

ROOT = Path(__file__).resolve().parents[2]


def _rows():
    # two participants on one task x method: 60 s with 9 s switching, 90 s with 9 s switching
    common = {"task": "screwdriver", "method": "cartesian", "resets_required": 0,
              "resets_requested": 0, "skill": 0.5, "mental_rotation_s": 3.0}
    return [
        {**common, "seed": 0, "success": True, "time_s": 60.0, "switches": 4, "switch_time_s": 9.0,
         "corrections_s": [0.3], "reaction_time_s": 0.21, "rotation_s_per_deg": 0.01},
        {**common, "seed": 1, "success": True, "time_s": 90.0, "switches": 6, "switch_time_s": 9.0,
         "corrections_s": [], "reaction_time_s": 0.24, "rotation_s_per_deg": 0.012},
    ]


def test_statistics_of_the_rows():
    (stats,) = task_method_stats(_rows())
    assert stats["switch_share"] == pytest.approx(18.0 / 150.0)
    assert stats["switches_per_min"] == pytest.approx(4.0)  # 4 / 1 min and 6 / 1.5 min
    # sample SD of (60, 90) is 21.21; the mean 75
    assert stats["cv_time"] == pytest.approx(21.2132 / 75.0, rel=1e-4)
    assert stats["mental_rotation_share"] == pytest.approx(6.0 / 150.0)
    assert stats["success_rate"] == 1.0


def test_the_report_holds_every_figure_its_data_and_sources(tmp_path):
    names = write_report(_rows(), tmp_path)
    for figure in ("switch_share", "cv_time", "success_rate", "times"):
        assert {f"{figure}.png", f"{figure}.svg", f"{figure}.csv"} <= set(names), figure
        assert (tmp_path / f"{figure}.png").stat().st_size > 1000
    report = (tmp_path / "report.md").read_text()
    assert "Herlant" in report and "Shepard & Metzler" in report and "Keele & Posner" in report
    assert "12.0%" in report  # the switching share, beside Herlant et al.'s 17 %
    data = json.loads((tmp_path / "calibration.json").read_text())
    assert data["correction_time_s"]["median"] == pytest.approx(0.3)
    assert set(data["references"]) == set(PUBLISHED_FIGURES)
    assert "screwdriver" in (tmp_path / "switch_share.csv").read_text()


def _people(times: list[float], successes: int) -> list[dict]:
    common = _rows()[0]
    return [{**common, "seed": i, "time_s": t, "success": i < successes}
            for i, t in enumerate(times)]


def test_the_success_rate_has_its_wilson_interval():
    (stats,) = task_method_stats(_people([60.0 + i for i in range(20)], successes=18))
    # R: prop.test(18, 20, correct = FALSE)$conf.int -> 0.6989663 0.9721335
    assert stats["success_rate"] == 0.9
    assert stats["success_rate_ci_low"] == pytest.approx(0.6989663, abs=1e-6)
    assert stats["success_rate_ci_high"] == pytest.approx(0.9721335, abs=1e-6)


def test_the_cv_interval_brackets_it_and_narrows_with_more_participants():
    rng = np.random.default_rng(3)
    widths = {}
    for n in (20, 320):  # times of CV 0.2 about 60 s; 16 times the participants
        runs = []
        for _ in range(3):
            times = list(60.0 * (1.0 + 0.2 * rng.standard_normal(n)))
            low, high = cv_interval(times)
            assert low < np.std(times, ddof=1) / np.mean(times) < high
            runs.append(high - low)
        widths[n] = np.mean(runs)
    assert low < 0.2 < high  # 320 participants: the population's CV
    assert widths[320] / widths[20] < 0.5  # about 1 / sqrt(16)
    assert cv_interval([50.0] * 5) == (0.0, 0.0)
    assert all(np.isnan(cv_interval([50.0, 60.0, 55.0, 70.0])))  # four: no interval


def test_the_share_interval_resamples_participants_with_their_own_time():
    rng = np.random.default_rng(5)
    widths = {}
    for n in (20, 320):  # trials of 60-180 s, each switching 10 % of its time give or take 3 points
        runs = []
        for _ in range(3):
            totals = rng.uniform(60.0, 180.0, n)
            parts = totals * np.clip(0.10 + 0.03 * rng.standard_normal(n), 0.0, None)
            low, high = share_interval(list(parts), list(totals))
            assert low < parts.sum() / totals.sum() < high
            runs.append(high - low)
        widths[n] = np.mean(runs)
    assert low < 0.10 < high  # 320 participants: the population's share
    assert widths[320] / widths[20] < 0.5  # about 1 / sqrt(16)
    # the share of the summed time, not the mean of the shares: one participant switching
    # 50 % of 600 s beside five at 10 % of 60 s is 336 / 900 = 37 % (the mean share: 17 %)
    low, high = share_interval([6.0] * 5 + [300.0], [60.0] * 5 + [600.0])
    assert low == pytest.approx(0.1) and 0.4 < high < 0.5
    assert share_interval([6.0] * 5, [60.0] * 5) == (0.1, 0.1)
    assert all(np.isnan(share_interval([6.0] * 4, [60.0] * 4)))  # four: no interval


def test_the_pooled_share_counts_each_participant_once_over_all_their_trials(tmp_path):
    # five participants: a short task switching 20 % of 50 s, a long one switching 5 % of 150 s
    rows = []
    for seed in range(5):
        base = {**_rows()[0], "seed": seed}
        rows += [{**base, "task": "screwdriver", "time_s": 50.0 + seed, "switch_time_s": 10.0},
                 {**base, "task": "unstack", "time_s": 150.0 + seed, "switch_time_s": 7.5}]
    rows.append({**_rows()[0], "method": "point_and_go"})  # one task only: no pooled figure
    (pooled,) = pooled_switch_share(rows)
    assert (pooled["task"], pooled["method"], pooled["n"], pooled["n_tasks"]) == (
        ALL_TASKS, "cartesian", 5, 2)
    assert pooled["switch_share"] == pytest.approx(87.5 / 1020.0)  # not the mean share, 12.5 %
    assert pooled["switch_share_ci_low"] < pooled["switch_share"] < pooled["switch_share_ci_high"]
    write_report(rows, tmp_path)
    report = (tmp_path / "report.md").read_text()
    low, high = pooled["switch_share_ci_low"], pooled["switch_share_ci_high"]
    assert f"over all tasks (each participant's trials together, as Herlant et al. report it): " \
           f"cartesian 8.6% ({low:.1%}-{high:.1%})." in report
    figure = (tmp_path / "switch_share.csv").read_text()
    assert f"{ALL_TASKS},cartesian,0.0857" in figure


def test_the_report_shows_each_interval(tmp_path):
    rows = _people([40.0, 50.0, 55.0, 60.0, 70.0, 80.0, 90.0, 100.0, 45.0, 65.0], successes=10)
    write_report(rows, tmp_path)
    (stats,) = task_method_stats(rows)
    report = (tmp_path / "report.md").read_text()
    cv = f"{stats['cv_time']:.2f} ({stats['cv_time_ci_low']:.2f}-{stats['cv_time_ci_high']:.2f})"
    assert f"| 100% (72%-100%) | 65.5 | {cv} |" in report  # Wilson for 10 of 10: 0.722-1
    share = (f"{stats['switch_share']:.1%} ({stats['switch_share_ci_low']:.1%}-"
             f"{stats['switch_share_ci_high']:.1%})")
    assert f"| {share} |" in report
    figure = (tmp_path / "cv_time.csv").read_text().splitlines()
    assert figure[0] == "task,method,cv_time,cv_time_ci_low,cv_time_ci_high"


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs Linux's /proc")
def test_a_report_that_cannot_be_written_is_refused_before_any_trial_runs(tmp_path):
    # before, the trials ran and the command failed at the end, when the report was written
    done = subprocess.run(
        [sys.executable, "-m", "hitl_study", "validate-participants", "--methods", "cartesian",
         "--tasks", "screwdriver", "--seeds", "1", "--report", "/proc/hitl-report"],
        cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(ROOT)}, capture_output=True,
        text=True, timeout=300)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        "error: /proc/hitl-report: cannot create it in /proc (No such file or directory)"]
    assert "simulated trials" not in done.stdout + done.stderr  # no progress bar: nothing ran
