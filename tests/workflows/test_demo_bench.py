"""``bench``'s demos section: the scripted demonstrator's success and real-time factor per stage-2 case."""

import pytest

from hitl_study.workflows.demo_bench import STAGE2_CASES, demonstrator_runs, summarize


def test_the_cases_are_every_stage2_task_and_pick_place_variant():
    assert [(t, p.get("objects")) for t, p in STAGE2_CASES] == [
        ("pour", None), ("scoop", None), ("recycle", None), ("pick_place", "ball_mug"), ("pick_place", "apple_basket"),
        ("pick_place", "tape_box"), ("pick_place", "screwdriver_cylinder")]


def test_summary_pools_the_episodes():
    rows = [{"seed": 0, "success": True, "required_reset": None, "sim_s": 20.0, "wall_s": 5.0, "cpu_s": 4.0},
            {"seed": 1, "success": False, "required_reset": "requested", "sim_s": 10.0, "wall_s": 5.0,
             "cpu_s": 2.0}]
    summary = summarize(rows)
    # 30 simulated s in 10 wall s; one of two solved
    assert summary["real_time_factor"] == pytest.approx(3.0)
    assert summary["real_time_factor_cpu"] == pytest.approx(5.0)  # 30 s in 6 CPU s
    assert summary["success_rate"] == pytest.approx(0.5) and summary["successes"] == 1
    assert summary["failed"] == {"1": "requested"}
    assert summary["meets_real_time_goal"] and not summary["meets_success_goal"]


def test_one_demonstrated_layout_is_a_row_with_its_times():
    rows = demonstrator_runs("pick_place", {"objects": "apple_basket"}, [1])
    assert len(rows) == 1 and rows[0]["seed"] == 1
    assert rows[0]["success"] is True and rows[0]["required_reset"] is None
    assert 5.0 < rows[0]["sim_s"] < 120.0 and rows[0]["wall_s"] > 0 and rows[0]["cpu_s"] > 0
