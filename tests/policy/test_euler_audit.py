"""HITL-D's Euler action on a half turn through the gimbal lock, and the seam-free reference."""

import numpy as np
from scipy.spatial.transform import Rotation

from hitl_study.policy import euler_audit as E
from hitl_study.policy.rotations import quaternion_to_matrix, seam_free_reference


def _pour_like_path():
    # tool x up (pitch -90 deg in extrinsic xyz), rolled half over about its horizontal z axis:
    # the pour's side grasp turned upside down
    upright = Rotation.from_matrix(np.column_stack([[0, 0, 1], [0, -1, 0], [1, 0, 0]]))
    ends = [upright, upright * Rotation.from_euler("z", 90, degrees=True),
            upright * Rotation.from_euler("z", 180, degrees=True)]
    return E.slerp_path([r.as_quat() for r in ends])


def test_slerp_path_steps_one_degree():
    path = Rotation.from_quat(_pour_like_path())
    steps = np.degrees((path[:-1].inv() * path[1:]).magnitude())
    assert 181 <= len(path) <= 183  # 90 deg in 90 steps (91 where rounding puts it just above 90)
    assert steps.max() <= 1.0 + 1e-9 and steps.min() > 0.98


def test_raw_euler_jumps_at_the_gimbal_lock_and_the_reference_removes_it():
    path = _pour_like_path()
    raw = E.summarise(E.euler_sweep(path))
    # starts and ends at pitch -+90 deg (R[2, 0] = +-1): roll and yaw jump on the first step off it
    assert raw["pitch_range_deg"] == [-90.0, 90.0] and raw["min_seam_distance_deg"] == 0.0
    assert raw["max_jump_deg"] > 45.0 and raw["jumps"] >= 1
    assert raw["max_normalised_jump"] > 0.5  # a quarter of the normalised range in one 1-deg step
    assert raw["max_roundtrip_error_deg"] < 1e-3  # the normaliser itself loses nothing
    fixed = E.summarise(E.euler_sweep(path, seam_free_reference(quaternion_to_matrix(path))))
    assert fixed["min_seam_distance_deg"] > 80.0 and fixed["max_jump_deg"] <= 1.0 + 1e-6
    assert fixed["jumps"] == 0


def test_yaw_wrap_is_a_raw_jump_the_circular_normaliser_removes():
    # a level tool pointing down, heading swept across 180 deg: yaw wraps from +179 to -179
    quats = [Rotation.from_euler("xyz", [180, 0, yaw], degrees=True).as_quat() for yaw in (170, 190)]
    sweep = E.euler_sweep(E.slerp_path(quats))
    assert sweep[E.JUMP_DEG].max() > 300.0
    assert sweep[E.NORMALISED_JUMP].max() < 0.25
    assert list(sweep.columns) == list(E.SWEEP_COLUMNS)
