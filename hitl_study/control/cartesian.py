"""``cartesian``: the study's two-mode baseline (translation; orientation), toggled by a button.

References
----------
docs/control.md (the original study code's mapping and caps).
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
from hitl_study.types import AXIS_TWIST, AXIS_X, AXIS_Y, DeviceState, RobotState, TwistCommand

TRANSLATION, ORIENTATION = 0, 1


@settings
class CartesianConfig(ControllerConfig):
    """Settings of :class:`CartesianController`.

    Attributes
    ----------
    twist_z_scale : float
        Factor on the twist axis for linear z in the translation mode (0.6 in the study code).
    """

    twist_z_scale: float = setting(0.6, "factor on twist for linear z (translation mode)", ge=0.0, le=1.0)


@CONTROLLERS.register("cartesian")
class CartesianController(Controller):
    """Two modes on a 3-axis stick; each mode maps the stick to one half of the twist.

    Notes
    -----
    With stick axes ``x``, ``y``, ``twist`` in [-1, 1] and caps ``c_lin``, ``c_ang``:

    - mode 0 (translation): ``linear = c_lin * (y, x, twist_z_scale * twist)``, ``angular = 0``
    - mode 1 (orientation): ``angular = c_ang * (y, -x, -twist)``, ``linear = 0``

    The orientation mode never commands a linear velocity, so the tool centre point stays put while
    the tool rotates about its own axes. The gripper follows the open / close buttons in both modes.
    """

    config_class = CartesianConfig
    mode_names = ("translation", "orientation")
    description = "Two modes: base-frame translation, tool-frame rotation (docs/control.md)"

    def command(self, device: DeviceState, state: RobotState) -> TwistCommand:
        cfg = self.config
        x, y, twist = device.axis(AXIS_X), device.axis(AXIS_Y), device.axis(AXIS_TWIST)
        zero = np.zeros(3)
        if self.mode == TRANSLATION:
            linear = np.asarray(cfg.linear_cap) * np.array([y, x, cfg.twist_z_scale * twist])
            return TwistCommand(linear=linear, angular=zero, gripper=gripper_command(device))
        angular = np.asarray(cfg.angular_cap) * np.array([y, -x, -twist])
        return TwistCommand(linear=zero, angular=angular, gripper=gripper_command(device))

    def axes_used(self, mode: int) -> tuple[str, ...]:
        self._check_mode(mode)
        return (AXIS_X, AXIS_Y, AXIS_TWIST)

    def dofs(self, mode: int) -> tuple[str, ...]:
        self._check_mode(mode)
        if mode == TRANSLATION:
            return (DOF_POS_X, DOF_POS_Y, DOF_POS_Z, DOF_GRIPPER)
        return (DOF_ROT_X, DOF_ROT_Y, DOF_ROT_Z, DOF_GRIPPER)
