"""``bench``'s trials section: a participant's trial timed as a whole, per controller."""

from __future__ import annotations

import pytest

from hitl_study.errors import UserInputError
from hitl_study.workflows.bench import trial_speed


def test_a_trial_is_timed_with_its_real_time_factor():
    row = trial_speed("cartesian", {}, 2.0)
    assert row["simulated_s"] == 2.0 and row["wall_s"] > 0
    assert row["real_time_factor"] == pytest.approx(2.0 / row["wall_s"], rel=0.01)


def test_a_missing_checkpoint_is_a_clear_error(tmp_path):
    with pytest.raises(UserInputError, match="hitl-study train-all --methods hitl_d"):
        trial_speed("hitl_d", {"policy_dir": str(tmp_path)}, 1.0)
