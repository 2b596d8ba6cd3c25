"""What an input device reports: named logical axes and buttons, independent of the hardware.

Devices turn raw hardware readings into a :class:`DeviceState`; controllers turn a device state and
the robot state into a twist. Devices know nothing of controllers.

Logical names and sign conventions (seen from the operator):

=============== ======================================================================
axis            meaning, positive direction
=============== ======================================================================
``x``           stick left/right, right positive
``y``           stick forward/back, forward (away from the operator) positive
``twist``       stick twist about its vertical axis, clockwise (seen from above) positive
``z``           up/down (Xbox triggers: right trigger up, left trigger down)
``rx``, ``ry``  second stick left/right and forward/back (Xbox right stick)
``rz``          third rotation axis (Xbox B positive, Y negative)
``throttle``    slider, forward positive
=============== ======================================================================

Buttons: ``mode`` (switch control mode), ``gripper_open``, ``gripper_close``, ``assist_toggle``
(switch shared-control assistance on/off), ``home`` (ask for the robot's home pose).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import TracebackType

AXIS_X = "x"
AXIS_Y = "y"
AXIS_TWIST = "twist"
AXIS_Z = "z"
AXIS_RX = "rx"
AXIS_RY = "ry"
AXIS_RZ = "rz"
AXIS_THROTTLE = "throttle"
AXES = (AXIS_X, AXIS_Y, AXIS_TWIST, AXIS_Z, AXIS_RX, AXIS_RY, AXIS_RZ, AXIS_THROTTLE)

BUTTON_MODE = "mode"
BUTTON_GRIPPER_OPEN = "gripper_open"
BUTTON_GRIPPER_CLOSE = "gripper_close"
BUTTON_ASSIST_TOGGLE = "assist_toggle"
BUTTON_HOME = "home"
BUTTONS = (BUTTON_MODE, BUTTON_GRIPPER_OPEN, BUTTON_GRIPPER_CLOSE, BUTTON_ASSIST_TOGGLE, BUTTON_HOME)


@dataclass(frozen=True)
class DeviceState:
    """One reading of an input device.

    Attributes
    ----------
    axes : dict of str to float
        Logical axis name -> value in [-1, 1]. Axes a device lacks are absent (read as 0).
    buttons : dict of str to bool
        Logical button name -> held down. Absent buttons read as released.

    Raises
    ------
    ValueError
        An axis value outside [-1, 1] or not finite (a device bug, not user input).

    Examples
    --------
    >>> s = DeviceState(axes={"x": 0.5}, buttons={"mode": True})
    >>> s.axis("x"), s.axis("twist"), s.button("mode"), s.button("home")
    (0.5, 0.0, True, False)
    """

    axes: Mapping[str, float] = field(default_factory=dict)
    buttons: Mapping[str, bool] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name, value in self.axes.items():
            if not (math.isfinite(value) and -1.0 <= value <= 1.0):
                raise ValueError(f"axis {name!r} = {value!r} is outside [-1, 1]")

    def axis(self, name: str) -> float:
        """Value of axis ``name`` (0.0 when the device has no such axis)."""
        return float(self.axes.get(name, 0.0))

    def button(self, name: str) -> bool:
        """Whether button ``name`` is held (False when the device has no such button)."""
        return bool(self.buttons.get(name, False))

    @classmethod
    def idle(cls) -> "DeviceState":
        """No axis deflected, no button held."""
        return cls()


def apply_dead_zone(value: float, dead_zone: float) -> float:
    """Zero inside ``|value| <= dead_zone`` and rescale the rest back onto [0, 1] in magnitude.

    Parameters
    ----------
    value : float
        Axis value in [-1, 1].
    dead_zone : float
        Half-width of the dead zone, in [0, 1).

    Returns
    -------
    float
        ``sign(v) * (|v| - d) / (1 - d)`` outside the dead zone, 0 inside, so the output is continuous
        and still reaches +-1 at full deflection.

    Examples
    --------
    >>> apply_dead_zone(0.75, 0.5), apply_dead_zone(0.4, 0.5), apply_dead_zone(-1.0, 0.5)
    (0.5, 0.0, -1.0)
    """
    magnitude = abs(value)
    if magnitude <= dead_zone:
        return 0.0
    return math.copysign(min((magnitude - dead_zone) / (1.0 - dead_zone), 1.0), value)


class InputDevice(ABC):
    """An input device: start it, read it once per control tick, stop it.

    Use it as a context manager (``with GamepadDevice("extreme3d") as pad: pad.read()``); ``read``
    on a device that was not started raises ``RuntimeError``.
    """

    name: str = "device"

    def __init__(self) -> None:
        self._started = False

    @property
    def started(self) -> bool:
        """Whether :meth:`start` ran and :meth:`stop` did not."""
        return self._started

    def start(self) -> "InputDevice":
        """Acquire the hardware (idempotent); returns the device."""
        if not self._started:
            self._open()
            self._started = True
        return self

    def stop(self) -> None:
        """Release the hardware (idempotent)."""
        if self._started:
            self._close()
            self._started = False

    def read(self) -> DeviceState:
        """The device's current state."""
        if not self._started:
            raise RuntimeError(f"{type(self).__name__}.read() before start()")
        return self._read()

    def __enter__(self) -> "InputDevice":
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()

    @abstractmethod
    def _open(self) -> None:
        """Open the hardware."""

    @abstractmethod
    def _close(self) -> None:
        """Close the hardware."""

    @abstractmethod
    def _read(self) -> DeviceState:
        """Read the hardware once."""
