"""What the simulated robot reports and what it accepts: the contract between sim and control.

Kept free of PyBullet so controllers, devices and simulated participants can be unit-tested without
a physics client.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class RobotState:
    """One control tick's view of the arm.

    Attributes
    ----------
    ee_position : ndarray, shape (3,)
        End-effector (tool centre point) position in the base frame, metres.
    ee_quaternion : ndarray, shape (4,)
        End-effector orientation in the base frame, scalar-last (x, y, z, w) like PyBullet and scipy.
    joint_positions : ndarray, shape (7,)
        Arm joint angles, radians.
    joint_velocities : ndarray, shape (7,)
        Arm joint velocities, rad/s.
    gripper_opening : float
        0 = closed, 1 = fully open.
    time_s : float
        Simulated time since the trial started, seconds.
    grasped_object : str or None
        Name of the task object held by the gripper (None when empty or unknown).
    """

    ee_position: np.ndarray
    ee_quaternion: np.ndarray
    joint_positions: np.ndarray
    joint_velocities: np.ndarray
    gripper_opening: float
    time_s: float = 0.0
    grasped_object: str | None = None


@dataclass(frozen=True)
class TwistCommand:
    """A Kortex-style twist in the "mixed" frame plus a gripper speed.

    Attributes
    ----------
    linear : ndarray, shape (3,)
        Linear velocity in the base frame, m/s.
    angular : ndarray, shape (3,)
        Angular velocity about the tool frame's x, y, z axes, rad/s.
    gripper : float
        Gripper speed command in [-1, 1]: negative closes, positive opens (scaled by the gripper speed
        cap in the robot).
    """

    linear: np.ndarray = field(default_factory=lambda: np.zeros(3))
    angular: np.ndarray = field(default_factory=lambda: np.zeros(3))
    gripper: float = 0.0

    @classmethod
    def zero(cls) -> "TwistCommand":
        return cls()
