import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hitl_study.sim import quaternions as Q


@pytest.fixture
def rotations():
    return Rotation.random(50, random_state=3)


def test_multiply_conjugate_and_matrix_agree_with_scipy(rotations):
    for a, b in zip(rotations[:25], rotations[25:]):
        assert np.allclose(Q.to_matrix(Q.multiply(a.as_quat(), b.as_quat())), (a * b).as_matrix())
        assert np.allclose(Q.to_matrix(Q.conjugate(a.as_quat())), a.inv().as_matrix())
        v = np.array([0.3, -1.0, 2.0])
        assert np.allclose(Q.rotate(a.as_quat(), v), a.apply(v))


def test_rotvec_round_trip_agrees_with_scipy(rotations):
    for r in rotations:
        assert np.allclose(Q.to_rotvec(r.as_quat()), r.as_rotvec())
        assert np.allclose(Q.to_matrix(Q.from_rotvec(r.as_rotvec())), r.as_matrix())
        assert np.allclose(Q.to_rotvec(-r.as_quat()), r.as_rotvec())  # q and -q: same rotation
    tiny = np.array([1e-14, -2e-14, 0.0])
    assert np.allclose(Q.to_rotvec(Q.from_rotvec(tiny)), tiny)
