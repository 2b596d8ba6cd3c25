"""Example hitl_study plugin: ``damped_cartesian``, a low-pass filtered Cartesian controller.

A controller plugin is a settings class (a subclass of ``ControllerConfig`` decorated with
``hitl_study.settings.settings``, fields made with ``setting``) plus a ``Controller`` subclass, exposed in the ``hitl_study.controllers`` entry-point
group. hitl_study loads it the first time a controller is looked up.
"""

from __future__ import annotations

import numpy as np

from hitl_study.control import CartesianConfig, CartesianController
from hitl_study.settings import setting, settings
from hitl_study.types import DeviceState, RobotState, TwistCommand

__all__ = ["DampedCartesianConfig", "DampedCartesianController"]


@settings
class DampedCartesianConfig(CartesianConfig):
    """Cartesian settings plus the filter's time constant."""

    time_constant_s: float = setting(0.2, "first-order low-pass time constant, s", gt=0.0)


class DampedCartesianController(CartesianController):
    """Cartesian control whose twist follows the stick through a first-order low-pass.

    Notes
    -----
    ``u_k = u_{k-1} + (dt / (tau + dt)) (c_k - u_{k-1})`` with ``dt`` from the robot state's clock;
    the filter restarts at zero on every mode switch so no rotation leaks into translation.
    """

    config_class = DampedCartesianConfig
    description = "Cartesian with a first-order low-pass on the twist (example plugin)"

    def reset(self) -> None:
        super().reset()
        self._filtered = np.zeros(6)
        self._last_time: float | None = None
        self._last_mode = 0

    def command(self, device: DeviceState, state: RobotState) -> TwistCommand:
        raw = super().command(device, state)
        if self.mode != self._last_mode:
            self._filtered = np.zeros(6)
            self._last_mode = self.mode
        dt = 0.0 if self._last_time is None else max(state.time_s - self._last_time, 0.0)
        self._last_time = state.time_s
        alpha = dt / (self.config.time_constant_s + dt)
        self._filtered = self._filtered + alpha * (np.concatenate([raw.linear, raw.angular])
                                                   - self._filtered)
        return TwistCommand(linear=self._filtered[:3].copy(), angular=self._filtered[3:].copy(),
                            gripper=raw.gripper)
