"""A person at the Xbox 360 pad, or the readings logged from one, drives the ``six_dof`` controller.

The gamepad source of ``hitl-study record-demos`` (:mod:`hitl_study.workflows.recording`): pass 1
is driven live by :func:`drive_with_device` and logs the readings, pass 2 replays them.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator

import numpy as np

from hitl_study.control.base import make_controller
from hitl_study.devices.base import InputDevice
from hitl_study.errors import UserInputError
from hitl_study.operators.demonstrator import DEMONSTRATOR_CONTROLLER, DemoStep
from hitl_study.sim.scene import TaskScene
from hitl_study.types import DeviceState, RobotState, TwistCommand


def _device_step(t_s: float, state: RobotState, cmd: TwistCommand, device: DeviceState) -> DemoStep:
    """The :class:`~hitl_study.operators.demonstrator.DemoStep` of a driven tick, before ``cmd`` is applied."""
    return DemoStep(t_s, state.ee_position, state.ee_quaternion, state.gripper_opening, np.asarray(cmd.linear),
                    np.asarray(cmd.angular), float(cmd.gripper), dict(device.axes))


def drive_with_device(scene: TaskScene, seed: int, readings: Iterator[DeviceState] | InputDevice,
                      timeout_s: float = 120.0, realtime: bool = False,
                      on_step: Callable | None = None) -> tuple[list[DeviceState], bool, list[np.ndarray]]:
    """A person (or logged readings) drives the ``six_dof`` controller on layout ``seed``.

    Parameters
    ----------
    scene : TaskScene
        Reset to ``seed`` first.
    seed : int
    readings : InputDevice or iterator of DeviceState
        A started device (read once per tick) or logged readings (replay); ends at success,
        a required reset, the timeout or the end of the readings.
    timeout_s : float
    realtime : bool
        Pace ticks to the wall clock (a person at the pad).
    on_step : callable, optional
        ``on_step(scene, step)`` with a :class:`~hitl_study.operators.demonstrator.DemoStep`-like
        record before each command is applied.

    Returns
    -------
    readings : list of DeviceState
        The readings used, one per tick (replay them for pass 2).
    success : bool
    positions : list of ndarray
        End-effector position before each tick.
    """
    controller = make_controller(DEMONSTRATOR_CONTROLLER)
    scene.reset(seed)
    controller.reset()
    hz = scene.world.control_hz
    used: list[DeviceState] = []
    positions: list[np.ndarray] = []
    source = iter(readings) if not isinstance(readings, InputDevice) else None
    start = time.perf_counter()
    for tick in range(int(round(timeout_s * hz))):
        if source is None:
            device = readings.read()
        elif (device := next(source, None)) is None:
            return used, False, positions  # the logged readings ran out
        state = scene.robot_state()
        cmd = controller.step(device, state)
        used.append(device)
        positions.append(np.asarray(state.ee_position, dtype=float))
        if on_step is not None:
            on_step(scene, _device_step(tick / hz, state, cmd, device))
        scene.step(cmd)
        status = scene.status()
        if status.success or status.required_reset:
            return used, bool(status.success), positions
        if realtime:
            time.sleep(max(0.0, start + (tick + 1) / hz - time.perf_counter()))
    return used, False, positions


def open_gamepad(mapping: str = "xbox360") -> InputDevice:
    """The Xbox 360 pad; ``UserInputError("not available here: no joystick")`` without one."""
    from hitl_study.devices.gamepad import GamepadDevice

    try:
        return GamepadDevice(mapping).start()
    except UserInputError as exc:
        raise UserInputError(f"--input gamepad not available here: no joystick ({exc})") from None
