"""Simulated participants solve the stage-1 tasks with both baseline methods (a subset of seeds).

The full check (20 participants per task x method) is ``hitl-study validate-participants``; its
figures are in docs/simulated_participants.md.
"""

import pytest

from hitl_study.operators.validate import run_simulated_trial, summarize

SEEDS = (0,)


@pytest.mark.parametrize("task", ["unstack", "screwdriver", "shape_match"])
def test_participants_solve_task_with_both_methods_switching_modes(task):
    rows = [run_simulated_trial(task, method, seed, timeout_s=180.0)
            for method in ("cartesian", "point_and_go") for seed in SEEDS]
    for summary in summarize(rows):
        assert summary["success_rate"] >= 0.5, summary
        assert summary["min_switches"] > 0, summary
    assert sum(r["success"] for r in rows) >= 1
