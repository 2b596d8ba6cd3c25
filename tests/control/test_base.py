"""Controller interface: factory, parameter validation, mode-switch counting, caps."""

from __future__ import annotations

import numpy as np
import pytest

from hitl_study.control import (
    CartesianConfig,
    describe_controllers,
    make_controller,
)
from hitl_study.errors import UserInputError
from hitl_study.registry import CONTROLLERS
from hitl_study.types import DeviceState


def test_builtins_are_registered_with_modes():
    rows = {r["name"]: r for r in describe_controllers()}
    assert {"cartesian", "point_and_go", "shared_orientation", "six_dof"} <= set(rows)
    assert rows["cartesian"]["modes"] == ["translation", "orientation"]
    assert rows["point_and_go"]["modes"] == ["point_and_go", "orient"]
    assert rows["shared_orientation"]["modes"] == ["shared"]
    gain = next(p for p in rows["shared_orientation"]["parameters"] if p["name"] == "gain")
    assert gain["default"] == pytest.approx(1.4324, abs=1e-4)


def test_make_controller_builds_the_config_from_params():
    c = make_controller("cartesian", twist_z_scale=0.5, linear_cap=[0.1, 0.1, 0.1])
    assert isinstance(c.config, CartesianConfig)
    assert c.config.linear_cap == (0.1, 0.1, 0.1)  # list coerced to tuple
    assert c.config.as_dict()["linear_cap"] == [0.1, 0.1, 0.1]
    assert c.n_modes == 2 and c.mode == 0 and c.mode_switches == 0


@pytest.mark.parametrize(
    ("name", "params", "message"),
    [
        ("nope", {}, "unknown controller 'nope'"),
        ("cartesian", {"gain": 1.0}, "unknown parameter 'gain' for controller 'cartesian'"),
        ("cartesian", {"twist_z_scale": "high"}, "'twist_z_scale' = 'high': expected a number"),
        ("cartesian", {"twist_z_scale": 1.5}, "'twist_z_scale' = 1.5: expected <= 1.0"),
        ("cartesian", {"linear_cap": [0.1, 0.1]}, "'linear_cap' = [0.1, 0.1]: expected 3 values"),
        ("cartesian", {"angular_cap": [0.1, 0.0, 0.1]}, "'angular_cap' = 0.0: expected > 0.0"),
        ("point_and_go", {"keep_flat": 1}, "'keep_flat' = 1: expected true/false"),
        ("point_and_go", {"keep_flat_modes": [2]}, "'keep_flat_modes'"),
        ("point_and_go", {"sweep_rate": -0.4}, "'sweep_rate' = 0.4: expected <= 0.3 (its cap)"),
        ("point_and_go", {"forward_speed": 0.08}, "'forward_speed' = 0.08: expected <= 0.05"),
        ("shared_orientation", {"gain": float("nan")}, "'gain' = nan: expected a finite number"),
        ("shared_orientation", {"source": "fixed"}, "'target_quaternion' is needed"),
        ("shared_orientation", {"source": "fixed", "target_quaternion": [0, 0, 0, 2]},
         "expected a unit quaternion"),
    ],
)
def test_bad_params_name_the_parameter(name, params, message):
    with pytest.raises(UserInputError) as err:
        make_controller(name, **params)
    assert message in str(err.value)


def _presses(controller, pattern, state):
    for held in pattern:
        controller.step(DeviceState(buttons={"mode": held}), state)


def test_every_mode_toggle_is_counted_on_press_edges_only(state_at):
    c = make_controller("cartesian")
    state = state_at()
    # held for several ticks counts once; 4 press edges in this pattern
    pattern = [False, True, True, True, False, True, False, False, True, True, False, True]
    modes = []
    for held in pattern:
        c.step(DeviceState(buttons={"mode": held}), state)
        modes.append(c.mode)
    assert c.mode_switches == 4
    assert modes == [0, 1, 1, 1, 1, 0, 0, 0, 1, 1, 1, 0]
    c.reset()
    assert (c.mode, c.mode_switches) == (0, 0)
    # a button held across reset is not a new press after it
    _presses(c, [True], state)
    assert c.mode_switches == 1


@pytest.mark.parametrize("name", ["shared_orientation", "six_dof"])
def test_one_mode_controllers_never_count_switches(name, state_at):
    c = make_controller(name)
    _presses(c, [True, False] * 5, state_at())
    assert (c.mode, c.mode_switches) == (0, 0)


def test_step_caps_every_axis(state_at):
    c = make_controller("six_dof")
    full = DeviceState(axes={a: 1.0 for a in ("x", "y", "z", "rx", "ry", "rz")},
                       buttons={"gripper_open": True})
    cmd = c.step(full, state_at())
    np.testing.assert_allclose(cmd.linear, [0.05, 0.05, 0.08])
    np.testing.assert_allclose(cmd.angular, [0.5, -0.3, -0.5])
    assert cmd.gripper == 1.0
    both = DeviceState(buttons={"gripper_open": True, "gripper_close": True})
    assert c.step(both, state_at()).gripper == 0.0
    assert c.step(DeviceState(buttons={"gripper_close": True}), state_at()).gripper == -1.0


def test_axes_and_dofs_describe_each_mode():
    c = make_controller("cartesian")
    assert c.dofs(0)[:3] == ("pos_x", "pos_y", "pos_z")
    assert c.dofs(1)[:3] == ("rot_x", "rot_y", "rot_z")
    assert set(c.axes_used(1)) == {"x", "y", "twist"}
    with pytest.raises(ValueError):
        c.dofs(2)


def test_registry_refuses_a_second_class_under_a_taken_name():
    class Other:
        """Not the class registered under that name."""

    with pytest.raises(ValueError):
        CONTROLLERS.register("cartesian")(Other)


def test_device_state_rejects_out_of_range_axes():
    with pytest.raises(ValueError):
        DeviceState(axes={"x": 1.5})
    assert DeviceState.idle().axis("x") == 0.0


def test_a_config_that_is_no_settings_class_is_refused_in_one_line():
    import dataclasses

    from hitl_study.control import CartesianController

    @dataclasses.dataclass(frozen=True)
    class LooseConfig:  # a plugin's stdlib dataclass: its values would go unchecked
        gain: float = 1.0

    class Loose(CartesianController):
        config_class = LooseConfig

    CONTROLLERS.add("test_loose", Loose)
    try:
        with pytest.raises(UserInputError, match="LooseConfig is not a settings class"):
            make_controller("test_loose", gain="high")
    finally:
        CONTROLLERS.remove("test_loose")
