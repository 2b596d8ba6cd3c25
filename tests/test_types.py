"""Phase targets: which orientations count as the target (yaw symmetry, free yaw)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hitl_study.types import Phase

DOWN = Rotation.from_euler("xyz", [180.0, 0.0, 30.0], degrees=True)


def _error_deg(phase: Phase, current: Rotation) -> float:
    return float(np.degrees((current.inv() * phase.nearest_target(current)).magnitude()))


@pytest.mark.parametrize("yaw", [-170.0, -45.0, 20.0, 95.0])
def test_free_yaw_ignores_a_turn_about_the_vertical(yaw):
    phase = Phase("place", "cube", np.zeros(3), DOWN.as_quat(), free_yaw=True)
    turned = Rotation.from_euler("z", yaw, degrees=True) * DOWN
    assert _error_deg(phase, turned) == pytest.approx(0.0, abs=1e-6)
    fixed = Phase("place", "cube", np.zeros(3), DOWN.as_quat())
    assert _error_deg(fixed, turned) == pytest.approx(abs(yaw), abs=1e-6)


@pytest.mark.parametrize("tilt", [3.0, 8.0, 20.0])
def test_free_yaw_still_counts_the_tilt(tilt):
    phase = Phase("place", "cube", np.zeros(3), DOWN.as_quat(), free_yaw=True)
    current = (Rotation.from_euler("x", tilt, degrees=True)
               * Rotation.from_euler("z", 60.0, degrees=True) * DOWN)
    assert _error_deg(phase, current) == pytest.approx(tilt, abs=1e-6)


def test_yaw_period_picks_the_nearest_symmetric_target():
    phase = Phase("grasp", "cube", np.zeros(3), DOWN.as_quat(), yaw_period=np.pi / 2)
    turned = Rotation.from_euler("z", 100.0, degrees=True) * DOWN
    assert _error_deg(phase, turned) == pytest.approx(10.0, abs=1e-6)
