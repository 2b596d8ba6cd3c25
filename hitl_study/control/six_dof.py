"""``six_dof``: one mode, all six twist components at once (the demonstrator's Xbox mapping).

References
----------
docs/control.md: Xbox 360 pad, left stick x/y and triggers translate, right stick and B/Y rotate.
"""

from __future__ import annotations


import numpy as np

from hitl_study.control.base import (
    DOF_GRIPPER,
    DOF_POS_X,
    DOF_POS_Y,
    DOF_POS_Z,
    DOF_ROT_X,
    DOF_ROT_Y,
    DOF_ROT_Z,
    Controller,
    ControllerConfig,
    gripper_command,
)
from hitl_study.registry import CONTROLLERS
from hitl_study.settings import setting, settings
from hitl_study.types import (
    AXIS_RX,
    AXIS_RY,
    AXIS_RZ,
    AXIS_X,
    AXIS_Y,
    AXIS_Z,
    DeviceState,
    RobotState,
    TwistCommand,
)


@settings
class SixDofConfig(ControllerConfig):
    """Settings of :class:`SixDofController` (the caps only)."""


@CONTROLLERS.register("six_dof")
class SixDofController(Controller):
    """Full 6-DoF twist from a two-stick pad.

    Notes
    -----
    ``linear = c_lin * (y, x, z)`` and ``angular = c_ang * (ry, -rx, -rz)``: the same signs as
    Cartesian's two modes, with the right stick in place of the stick in orientation mode.
    """

    config_class = SixDofConfig
    mode_names = ("six_dof",)
    description = "One mode, full twist: left stick + triggers translate, right stick + B/Y rotate"

    def command(self, device: DeviceState, state: RobotState) -> TwistCommand:
        cfg = self.config
        linear = np.asarray(cfg.linear_cap) * np.array(
            [device.axis(AXIS_Y), device.axis(AXIS_X), device.axis(AXIS_Z)])
        angular = np.asarray(cfg.angular_cap) * np.array(
            [device.axis(AXIS_RY), -device.axis(AXIS_RX), -device.axis(AXIS_RZ)])
        return TwistCommand(linear=linear, angular=angular, gripper=gripper_command(device))

    def axes_used(self, mode: int) -> tuple[str, ...]:
        self._check_mode(mode)
        return (AXIS_X, AXIS_Y, AXIS_Z, AXIS_RX, AXIS_RY, AXIS_RZ)

    def dofs(self, mode: int) -> tuple[str, ...]:
        self._check_mode(mode)
        return (DOF_POS_X, DOF_POS_Y, DOF_POS_Z, DOF_ROT_X, DOF_ROT_Y, DOF_ROT_Z, DOF_GRIPPER)
