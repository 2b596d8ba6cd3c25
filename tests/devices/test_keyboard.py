"""KeyboardDevice: PyBullet key-event dicts -> logical axes and buttons."""

from __future__ import annotations

import pybullet as p
import pytest

from hitl_study.devices import KeyboardDevice
from hitl_study.devices.keyboard import key_code
from hitl_study.errors import UserInputError

DOWN, TRIGGERED, RELEASED = p.KEY_IS_DOWN, p.KEY_WAS_TRIGGERED, p.KEY_WAS_RELEASED


def feed(events):
    box = {"events": events}
    device = KeyboardDevice(events=lambda: box["events"])
    return device, box


def test_key_codes_match_pybullet():
    assert key_code("left") == p.B3G_LEFT_ARROW and key_code("page_up") == p.B3G_PAGE_UP
    assert key_code("space") == p.B3G_SPACE and key_code("F1".lower()) == p.B3G_F1
    assert key_code("M") == ord("m")
    with pytest.raises(UserInputError, match="unknown key name 'leftt'"):
        key_code("leftt")


def test_key_map():
    device, box = feed({p.B3G_UP_ARROW: DOWN, p.B3G_LEFT_ARROW: DOWN | TRIGGERED, ord("."): DOWN})
    with device:
        s = device.read()
        assert (s.axis("y"), s.axis("x"), s.axis("twist")) == (1.0, -1.0, 1.0)
        box["events"] = {p.B3G_RIGHT_ARROW: DOWN, p.B3G_LEFT_ARROW: DOWN, ord("q"): DOWN}
        s = device.read()
        assert s.axis("x") == 0.0 and s.button("gripper_close") and not s.button("gripper_open")
        box["events"] = {ord("m"): RELEASED}
        assert not device.read().button("mode")
        # a tap shorter than a tick (triggered and released in one poll) still reads as held once
        box["events"] = {p.B3G_SPACE: TRIGGERED | RELEASED}
        assert device.read().button("mode")


def test_bad_key_in_a_mapping_file(tmp_path):
    path = tmp_path / "keys.yaml"
    path.write_text("name: k\naxes:\n  x: {positive: rightarrow}\n")
    with pytest.raises(UserInputError, match="unknown key name 'rightarrow'"):
        KeyboardDevice(path, events=dict)
    path.write_text("name: k\nbuttons:\n  jump: space\n")
    with pytest.raises(UserInputError) as err:
        KeyboardDevice(path, events=dict)
    assert str(err.value).startswith(f"{path}:3: buttons.jump") and "'mode'" in str(err.value)


def test_reads_a_real_pybullet_client():
    client = p.connect(p.DIRECT)
    try:
        with KeyboardDevice(client=client) as device:
            s = device.read()  # DIRECT has no window: nothing pressed
        assert not any(s.buttons.values()) and not any(s.axes.values())
    finally:
        p.disconnect(client)
