"""Device mapping YAMLs: the shipped mappings' semantics and errors naming file, line and key."""

from __future__ import annotations

import pytest

from hitl_study.devices import load_gamepad_mapping, load_keyboard_mapping, shipped_mappings
from hitl_study.devices.base import apply_dead_zone
from hitl_study.errors import UserInputError


def test_shipped_mappings_load():
    assert {"extreme3d", "xbox360", "keyboard"} <= set(shipped_mappings())
    assert load_gamepad_mapping("extreme3d").name == "extreme3d"
    assert load_gamepad_mapping("xbox360").name == "xbox360"
    assert load_keyboard_mapping().name == "keyboard"


def test_extreme3d_semantics():
    m = load_gamepad_mapping("extreme3d")
    # raw y is negative when pushed forward; logical y is positive forward
    s = m.to_state({0: 0.5, 1: -1.0, 2: 0.02, 3: -1.0}, {0: True})
    assert s.axis("y") == 1.0
    assert s.axis("x") == pytest.approx(apply_dead_zone(0.5, 0.05))
    assert s.axis("twist") == 0.0  # inside its dead zone
    assert s.axis("throttle") == 1.0
    assert s.button("gripper_close") and not s.button("gripper_open") and not s.button("mode")
    s = m.to_state({}, {1: True, 2: True})
    assert s.button("gripper_open") and s.button("mode")


def test_xbox360_semantics():
    m = load_gamepad_mapping("xbox360")
    # triggers rest at -1: released reads 0; right trigger up, left trigger down
    assert m.to_state({2: -1.0, 5: -1.0}, {}).axis("z") == 0.0
    assert m.to_state({2: -1.0, 5: 1.0}, {}).axis("z") == 1.0
    assert m.to_state({2: 1.0, 5: -1.0}, {}).axis("z") == -1.0
    assert m.to_state({2: 1.0, 5: 1.0}, {}).axis("z") == 0.0
    # right stick + B / Y rotate
    s = m.to_state({3: 1.0, 4: -1.0}, {1: True})
    assert (s.axis("rx"), s.axis("ry"), s.axis("rz")) == (1.0, 1.0, 1.0)
    assert m.to_state({}, {3: True}).axis("rz") == -1.0
    s = m.to_state({}, {4: True, 5: True, 6: True, 7: True})
    assert s.button("gripper_open") and s.button("gripper_close")
    assert s.button("home") and s.button("assist_toggle")


def test_dead_zone_rescales_to_full_range():
    assert apply_dead_zone(0.05, 0.1) == 0.0
    assert apply_dead_zone(0.55, 0.1) == pytest.approx(0.5)
    assert apply_dead_zone(-1.0, 0.1) == -1.0


@pytest.mark.parametrize(
    ("text", "line", "fragment"),
    [
        ("name: pad\naxes:\n  x: {axis: 0}\n  yaw: {axis: 1}\n", 4, "axes.yaw"),
        ("name: pad\naxes:\n  x: {axis: 0, button: 1}\n", 3, "exactly one of 'axis' or 'button'"),
        ("name: pad\naxes:\n  x: {axis: 0, deadzone: 0.1}\n", 3, "unknown key"),
        ("name: pad\naxes:\n  x: {axis: 0, dead_zone: 1.5}\n", 3, "dead_zone"),
        ("name: pad\nbuttons:\n  mode: 1\n  fire: 2\n", 4, "(got 'fire')"),
        ("axes: {}\n", 1, "missing required key"),
    ],
)
def test_bad_mapping_errors_name_file_line_and_key(tmp_path, text, line, fragment):
    path = tmp_path / "pad.yaml"
    path.write_text(text)
    with pytest.raises(UserInputError) as err:
        load_gamepad_mapping(path)
    message = str(err.value)
    assert message.startswith(f"{path}:{line}") and fragment in message


def test_unknown_mapping_name_lists_the_shipped_ones():
    with pytest.raises(UserInputError, match="extreme3d"):
        load_gamepad_mapping("joystick9000")
