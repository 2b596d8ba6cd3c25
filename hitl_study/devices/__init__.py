"""Input devices: keyboard (PyBullet GUI) and pygame gamepads, mapped to logical axes and buttons.

Devices know nothing of controllers; controllers consume :class:`DeviceState`.
"""

from hitl_study.devices.base import AXES, BUTTONS, DeviceState, InputDevice, apply_dead_zone
from hitl_study.devices.gamepad import GamepadDevice
from hitl_study.devices.keyboard import KeyboardDevice
from hitl_study.devices.mapping import (
    GamepadMapping,
    KeyboardMapping,
    load_gamepad_mapping,
    load_keyboard_mapping,
    shipped_mappings,
)

__all__ = [
    "AXES", "BUTTONS", "DeviceState", "GamepadDevice", "GamepadMapping", "InputDevice",
    "KeyboardDevice", "KeyboardMapping", "apply_dead_zone", "load_gamepad_mapping",
    "load_keyboard_mapping", "shipped_mappings",
]
