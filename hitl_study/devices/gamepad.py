"""Gamepads and joysticks through pygame (the ``gamepad`` extra), mapped by a YAML file.

pygame is imported when the device starts, behind an install hint. The device reads pygame's event
queue (``JOYAXISMOTION``, ``JOYBUTTONDOWN``/``UP``, ``JOYHATMOTION`` ignored), so the same code path
serves a real joystick and events posted with ``pygame.event.post`` (tests, SDL's dummy drivers).
"""

from __future__ import annotations

import os
from pathlib import Path
from types import ModuleType

from hitl_study.devices.base import InputDevice
from hitl_study.devices.mapping import GamepadMapping, load_gamepad_mapping
from hitl_study.errors import UserInputError
from hitl_study.extras import missing_extra
from hitl_study.types import DeviceState

INSTALL_HINT = missing_extra(ModuleNotFoundError(name="pygame"))  # the extras' one wording


def import_pygame() -> ModuleType:
    """Import pygame quietly, or raise ``UserInputError`` with the install hint."""
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    try:
        import pygame
    except ImportError:
        raise UserInputError(INSTALL_HINT) from None
    return pygame


class GamepadDevice(InputDevice):
    """A pygame joystick read through a :class:`~hitl_study.devices.mapping.GamepadMapping`.

    Parameters
    ----------
    mapping : str, Path or GamepadMapping
        Shipped mapping name (``"extreme3d"``, ``"xbox360"``), a YAML path, or a loaded mapping.
    joystick_index : int
        Which connected joystick to open.
    require_joystick : bool
        When False, start without a connected joystick and accept events from any instance (tests
        that post events; a pad plugged in later is picked up from ``JOYDEVICEADDED``).

    Notes
    -----
    ``start`` sets ``SDL_JOYSTICK_ALLOW_BACKGROUND_EVENTS=1`` (the PyBullet window, not pygame, has
    the focus) and, when unset, ``SDL_VIDEODRIVER=dummy`` (pygame's event queue needs its video
    subsystem, but no window is opened).
    """

    name = "gamepad"

    def __init__(
        self,
        mapping: str | Path | GamepadMapping = "extreme3d",
        joystick_index: int = 0,
        require_joystick: bool = True,
    ) -> None:
        super().__init__()
        self.mapping = mapping if isinstance(mapping, GamepadMapping) else load_gamepad_mapping(mapping)
        self.joystick_index = joystick_index
        self.require_joystick = require_joystick
        self._pygame: ModuleType | None = None
        self._joystick = None
        self._instance_id: int | None = None
        self.raw_axes: dict[int, float] = {}
        self.raw_buttons: dict[int, bool] = {}

    def _open(self) -> None:
        os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
        os.environ.setdefault("SDL_JOYSTICK_ALLOW_BACKGROUND_EVENTS", "1")
        pg = import_pygame()
        pg.display.init()
        pg.joystick.init()
        self._pygame = pg
        self.raw_axes.clear()
        self.raw_buttons.clear()
        count = pg.joystick.get_count()
        if count > self.joystick_index:
            self._attach(pg.joystick.Joystick(self.joystick_index))
        elif self.require_joystick:
            pg.joystick.quit()
            raise UserInputError(
                f"no joystick number {self.joystick_index} connected ({count} found) "
                f"for mapping {self.mapping.name!r}"
            )

    def _attach(self, joystick) -> None:  # noqa: ANN001 - a pygame.joystick.JoystickType
        self._joystick = joystick
        self._instance_id = joystick.get_instance_id()
        # a fresh device reports only changes: start from its current readings
        for i in range(joystick.get_numaxes()):
            self.raw_axes[i] = float(joystick.get_axis(i))
        for i in range(joystick.get_numbuttons()):
            self.raw_buttons[i] = bool(joystick.get_button(i))

    def _close(self) -> None:
        if self._pygame is not None:
            self._pygame.joystick.quit()
        self._joystick = None
        self._instance_id = None

    def _mine(self, event) -> bool:  # noqa: ANN001 - a pygame.event.Event
        instance = getattr(event, "instance_id", getattr(event, "joy", None))
        return self._instance_id is None or instance == self._instance_id

    def handle_event(self, event) -> None:  # noqa: ANN001 - a pygame.event.Event
        """Update the raw readings from one pygame event (other event types are ignored)."""
        pg = self._pygame
        if event.type == pg.JOYDEVICEADDED and self._joystick is None:
            if event.device_index == self.joystick_index:
                self._attach(pg.joystick.Joystick(event.device_index))
        elif not self._mine(event):
            return
        elif event.type == pg.JOYAXISMOTION:
            self.raw_axes[event.axis] = float(event.value)
        elif event.type == pg.JOYBUTTONDOWN:
            self.raw_buttons[event.button] = True
        elif event.type == pg.JOYBUTTONUP:
            self.raw_buttons[event.button] = False
        elif event.type == pg.JOYDEVICEREMOVED and event.instance_id == self._instance_id:
            # unplugged: nothing held any more
            self._joystick = None
            self.raw_axes.clear()
            self.raw_buttons.clear()

    def _read(self) -> DeviceState:
        pg = self._pygame
        for event in pg.event.get(
            [pg.JOYAXISMOTION, pg.JOYBUTTONDOWN, pg.JOYBUTTONUP, pg.JOYDEVICEADDED,
             pg.JOYDEVICEREMOVED]
        ):
            self.handle_event(event)
        return self.mapping.to_state(self.raw_axes, self.raw_buttons)
