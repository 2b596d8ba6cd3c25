"""Rotation representations against scipy.spatial.transform.Rotation."""

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from hitl_study.policy import rotations as rot


@pytest.fixture
def matrices():
    return Rotation.random(200, random_state=3).as_matrix()


def test_6d_is_first_two_columns_and_round_trips(matrices):
    d6 = rot.matrix_to_rotation_6d(matrices)
    assert d6.shape == (200, 6)
    np.testing.assert_allclose(d6[:, :3], matrices[:, :, 0])
    np.testing.assert_allclose(d6[:, 3:], matrices[:, :, 1])
    back = rot.rotation_6d_to_matrix(d6)
    np.testing.assert_allclose(back, matrices, atol=1e-12)
    # scipy's own quaternion of the reconstruction equals the original rotation
    diff = Rotation.from_matrix(back) * Rotation.from_matrix(matrices).inv()
    assert np.max(diff.magnitude()) < 1e-9


def test_rows_convention_would_give_transpose(matrices):
    rows = np.concatenate([matrices[:, 0, :], matrices[:, 1, :]], axis=-1)
    np.testing.assert_allclose(rot.rotation_6d_to_matrix(rows), np.swapaxes(matrices, 1, 2), atol=1e-12)


def test_torch_and_numpy_agree(matrices):
    t = torch.from_numpy(matrices)
    np.testing.assert_allclose(rot.matrix_to_rotation_6d(t).numpy(), rot.matrix_to_rotation_6d(matrices))
    noisy = rot.matrix_to_rotation_6d(matrices) + np.random.default_rng(0).normal(0, 0.3, (200, 6))
    np.testing.assert_allclose(
        rot.rotation_6d_to_matrix(torch.from_numpy(noisy)).numpy(), rot.rotation_6d_to_matrix(noisy), atol=1e-12
    )


def test_gram_schmidt_gives_proper_rotation_from_arbitrary_vectors():
    rng = np.random.default_rng(1)
    a1, a2 = rng.normal(size=(500, 3)) * 5, rng.normal(size=(500, 3)) * 0.1
    r = rot.gram_schmidt(a1, a2)
    np.testing.assert_allclose(r @ np.swapaxes(r, 1, 2), np.broadcast_to(np.eye(3), r.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(r), 1.0, atol=1e-12)
    # first column keeps a1's direction, second lies in the a1-a2 plane on a2's side
    np.testing.assert_allclose(r[:, :, 0], a1 / np.linalg.norm(a1, axis=1, keepdims=True), atol=1e-12)
    assert np.all(np.sum(r[:, :, 1] * a2, axis=1) > 0)
    assert np.max(np.abs(np.sum(r[:, :, 2] * a2, axis=1))) < 1e-12


def test_euler_matches_scipy_extrinsic_xyz(matrices):
    euler = rot.matrix_to_euler(matrices)
    np.testing.assert_allclose(euler, Rotation.from_matrix(matrices).as_euler("xyz"), atol=1e-12)
    np.testing.assert_allclose(rot.euler_to_matrix(euler), matrices, atol=1e-12)
    # extrinsic xyz means R = Rz(yaw) Ry(pitch) Rx(roll)
    roll, pitch, yaw = 0.3, -0.4, 2.0
    expected = (Rotation.from_rotvec([0, 0, yaw]) * Rotation.from_rotvec([0, pitch, 0])
                * Rotation.from_rotvec([roll, 0, 0])).as_matrix()
    np.testing.assert_allclose(rot.euler_to_matrix(np.array([roll, pitch, yaw])), expected, atol=1e-12)


def test_euler_at_gimbal_lock_still_reconstructs():
    r = Rotation.from_euler("xyz", [0.7, np.pi / 2, 0.2]).as_matrix()
    np.testing.assert_allclose(rot.euler_to_matrix(rot.matrix_to_euler(r)), r, atol=1e-7)


def test_quaternion_is_scalar_last(matrices):
    q = Rotation.from_matrix(matrices).as_quat()  # xyzw
    np.testing.assert_allclose(rot.quaternion_to_matrix(q), matrices, atol=1e-12)
    q2 = rot.matrix_to_quaternion(matrices)
    assert np.all(q2[:, 3] >= 0)
    np.testing.assert_allclose(rot.quaternion_to_matrix(q2), matrices, atol=1e-12)


def test_geodesic_angle_matches_scipy_magnitude(matrices):
    other = Rotation.random(200, random_state=4).as_matrix()
    expected = np.degrees((Rotation.from_matrix(matrices).inv() * Rotation.from_matrix(other)).magnitude())
    np.testing.assert_allclose(rot.geodesic_angle_deg(matrices, other), expected, atol=1e-6)
    np.testing.assert_allclose(
        rot.geodesic_angle_deg(torch.from_numpy(matrices), torch.from_numpy(other)).numpy(), expected, atol=1e-5
    )
    assert np.max(rot.geodesic_angle_deg(matrices, matrices)) < 1e-5


def test_wrap_angle():
    np.testing.assert_allclose(rot.wrap_angle(np.array([np.pi + 0.1, -np.pi - 0.1, 0.5, 7.0])),
                               [-np.pi + 0.1, np.pi - 0.1, 0.5, 7.0 - 2 * np.pi])
