"""Shared orientation control: the HITL-D law (dead band, gain, caps), pass-through translation,
assistance toggle, latency log, asynchronous source."""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hitl_study.control import (
    SharedOrientationConfig,
    SharedOrientationController,
    make_controller,
    orientation_error,
    orientation_law,
)
from hitl_study.control.sources import FixedOrientation, HoldOrientation, OrientationSource
from hitl_study.errors import UserInputError
from hitl_study.registry import CONTROLLERS, SOURCES
from hitl_study.types import DeviceState

K = 0.025 * 180.0 / math.pi  # the study code's 0.05/deg x 0.5 in rad/s per rad


def test_error_is_the_tool_frame_rotation_vector():
    current = Rotation.from_euler("zyx", [40, -20, 70], degrees=True)
    step = Rotation.from_rotvec([0.1, -0.2, 0.05])  # about the current tool axes
    target = current * step
    e = orientation_error(current.as_matrix(), target.as_matrix())
    np.testing.assert_allclose(e, [0.1, -0.2, 0.05], atol=1e-12)
    # a base-frame reading would differ: the law must not use it
    base = (target * current.inv()).as_rotvec()
    assert np.linalg.norm(base - e) > 0.05


def test_dead_band_is_per_axis_half_a_degree():
    current = np.eye(3)
    target = Rotation.from_rotvec(np.radians([0.4, 0.6, -0.45])).as_matrix()
    omega = orientation_law(current, target)
    assert omega[0] == 0.0 and omega[2] == 0.0
    assert omega[1] == pytest.approx(K * math.radians(0.6), rel=1e-6)


def test_gain_is_linear_and_configurable():
    current = Rotation.from_euler("x", 30, degrees=True).as_matrix()
    for deg in (2.0, 5.0, 10.0):
        target = current @ Rotation.from_euler("z", deg, degrees=True).as_matrix()
        np.testing.assert_allclose(orientation_law(current, target), [0, 0, K * math.radians(deg)],
                                   atol=1e-12)
        np.testing.assert_allclose(orientation_law(current, target, gain=0.5),
                                   [0, 0, 0.5 * math.radians(deg)], atol=1e-12)
    assert K == pytest.approx(1.4324, abs=1e-4)


def test_caps_clip_each_axis():
    target = Rotation.from_rotvec([1.0, -1.0, 0.8]).as_matrix()
    np.testing.assert_allclose(orientation_law(np.eye(3), target), [0.5, -0.3, 0.5])
    np.testing.assert_allclose(orientation_law(np.eye(3), target, caps=(0.1, 0.1, 0.1)),
                               [0.1, -0.1, 0.1])


def far_target() -> FixedOrientation:
    return FixedOrientation(Rotation.from_euler("xyz", [30, -40, 50], degrees=True).as_quat())


def test_zero_user_input_gives_zero_linear_command(state_at):
    c = SharedOrientationController(source=far_target())
    for k, rotation in enumerate(Rotation.random(20, random_state=5)):
        cmd = c.step(DeviceState.idle(), state_at(rotation, time_s=k / 30))
        assert np.all(cmd.linear == 0.0)
        assert np.linalg.norm(cmd.angular) > 0.1  # while the policy rotates
    assert c.targets_used == [True] * 20


def test_user_translation_passes_through_and_user_rotation_is_summed(state_at):
    target = far_target()
    c = SharedOrientationController(source=target)
    cart = make_controller("cartesian")
    device = DeviceState(axes={"x": 0.3, "y": -0.7, "twist": 0.5})
    state = state_at()
    np.testing.assert_allclose(c.step(device, state).linear, cart.step(device, state).linear)
    law = orientation_law(Rotation.from_quat(state.ee_quaternion).as_matrix(), target.matrix)
    user = DeviceState(axes={"rx": 0.2, "ry": 0.0, "rz": -0.1})
    expected = np.clip(law + np.array([0.0, -0.2 * 0.3, 0.1 * 0.5]), [-0.5, -0.3, -0.5],
                       [0.5, 0.3, 0.5])
    np.testing.assert_allclose(c.step(user, state).angular, expected, atol=1e-12)


def test_closed_loop_reaches_the_target_without_translating(state_at):
    target = Rotation.from_euler("xyz", [20, -15, 35], degrees=True)
    c = SharedOrientationController(source=FixedOrientation(target.as_quat()))
    rotation, dt = Rotation.identity(), 1.0 / 30.0
    for k in range(300):
        cmd = c.step(DeviceState.idle(), state_at(rotation, time_s=k * dt))
        assert np.all(cmd.linear == 0.0)
        rotation = rotation * Rotation.from_rotvec(cmd.angular * dt)
    residual = orientation_error(rotation.as_matrix(), target.as_matrix())
    assert np.all(np.abs(residual) < math.radians(0.5))  # inside the dead band


def test_assistance_toggle_and_no_mode_switches(state_at):
    c = SharedOrientationController(source=far_target())
    state = state_at()
    assert c.assistance
    on = c.step(DeviceState.idle(), state)
    c.step(DeviceState(buttons={"assist_toggle": True, "mode": True}), state)  # press: off
    assert not c.assistance
    held = c.step(DeviceState(buttons={"assist_toggle": True}), state)  # still held: stays off
    np.testing.assert_allclose(held.angular, 0.0)
    c.step(DeviceState.idle(), state)
    c.step(DeviceState(buttons={"assist_toggle": True}), state)  # second press: on
    assert c.assistance
    np.testing.assert_allclose(c.step(DeviceState.idle(), state).angular, on.angular)
    assert c.mode_switches == 0 and c.n_modes == 1
    assert np.isnan(c.latencies_s[1]) and not c.targets_used[1]


class ReportingSource(OrientationSource):
    """A source that reports its own inference time."""

    latency_s = 0.123

    def target(self, observation):
        return np.eye(3)


def test_latency_is_logged_per_step(state_at):
    c = SharedOrientationController(source=ReportingSource())
    for _ in range(4):
        c.step(DeviceState.idle(), state_at())
    assert c.latencies_s == [0.123] * 4
    measured = SharedOrientationController(source=far_target())
    measured.step(DeviceState.idle(), state_at())
    assert 0.0 <= measured.latencies_s[0] < 0.05


class SlowSource(OrientationSource):
    """Takes ``delay_s`` per inference, counts calls, proposes a different target per call."""

    def __init__(self, delay_s: float) -> None:
        self.delay_s = delay_s
        self.calls = 0
        self.threads: set[str] = set()

    def target(self, observation):
        self.threads.add(threading.current_thread().name)
        time.sleep(self.delay_s)
        self.calls += 1
        return Rotation.from_euler("z", 10 * self.calls, degrees=True).as_matrix()


def test_asynchronous_source_is_held_while_inference_is_slower_than_the_loop(state_at):
    source = SlowSource(0.06)
    c = SharedOrientationController(SharedOrientationConfig(asynchronous=True), source=source)
    state = state_at(Rotation.identity())
    try:
        first = c.step(DeviceState.idle(), state)  # nothing finished yet: no rotation
        np.testing.assert_allclose(first.angular, 0.0)
        assert c.wait_for_target(5.0)
        commands = []
        for _ in range(15):  # a 100 Hz loop against a ~16 Hz source
            commands.append(c.step(DeviceState.idle(), state).angular)
            time.sleep(0.01)
    finally:
        c.close()
    assert c.targets_used[0] is False and all(c.targets_used[1:])
    assert source.threads == {"orientation-source"}
    assert source.calls < 10  # far fewer inferences than steps
    # held: consecutive steps reuse the same finished target
    repeats = sum(np.allclose(a, b) for a, b in zip(commands, commands[1:]))
    assert repeats >= 7
    assert all(lat >= 0.06 for lat in c.latencies_s[1:])


def test_source_errors_surface_in_the_control_thread(state_at):
    class Broken(OrientationSource):
        def target(self, observation):
            raise RuntimeError("policy crashed")

    c = SharedOrientationController(SharedOrientationConfig(asynchronous=True), source=Broken())
    try:
        c.step(DeviceState.idle(), state_at())
        c._worker.wait(1, 5.0)
        with pytest.raises(RuntimeError, match="policy crashed"):
            c.step(DeviceState.idle(), state_at())
    finally:
        c.close()


def test_sources_by_name(state_at):
    hold = make_controller("shared_orientation")  # 'hold' keeps the first orientation seen
    start = Rotation.from_euler("y", 20, degrees=True)
    assert np.allclose(hold.step(DeviceState.idle(), state_at(start)).angular, 0.0)
    turned = start * Rotation.from_euler("x", 5, degrees=True)
    omega = hold.step(DeviceState.idle(), state_at(turned)).angular
    np.testing.assert_allclose(omega, [-K * math.radians(5), 0, 0], atol=1e-9)
    # a source comes from the SOURCES registry only: a module path in a protocol runs no code
    for spec in ("nonsense", "hitl_study.control.sources:HoldOrientation", "os:abort"):
        with pytest.raises(UserInputError, match="expected a registered orientation source"):
            make_controller("shared_orientation", source=spec)
    SOURCES.add("test_not_a_source", lambda config: 3.14)
    try:
        with pytest.raises(UserInputError, match="built a float, not an OrientationSource"):
            make_controller("shared_orientation", source="test_not_a_source")
    finally:
        SOURCES.remove("test_not_a_source")
    fixed = make_controller("shared_orientation", source="fixed", target_quaternion=[0, 0, 0, 1])
    np.testing.assert_allclose(fixed.source.matrix, np.eye(3))


def test_every_shared_method_is_the_one_controller_with_its_own_source():
    from hitl_study.control import PlanOrientation, PolicySource

    sources = {name: type(make_controller(name).source) for name in
               ("hitl_d", "hitl_hgd", "hitl_oracle", "shared_orientation")}
    assert sources == {"hitl_d": PolicySource, "hitl_hgd": PolicySource,
                       "hitl_oracle": PlanOrientation, "shared_orientation": HoldOrientation}
    for name in sources:
        assert type(make_controller(name)) is SharedOrientationController
    assert make_controller("hitl_hgd").source.method == "hitl_hgd"
    # a source type with settings of its own is its method's, not shared_orientation's
    with pytest.raises(UserInputError, match="use the controller 'hitl_oracle'"):
        make_controller("shared_orientation", source="hitl_oracle")
    # the checkpoint is named, not looked up: no file is touched here
    request = CONTROLLERS.get("hitl_hgd").checkpoint_request(make_controller("hitl_hgd").config,
                                                             "unstack")
    assert (request.method, request.path, request.key) == (
        "hitl_hgd", "policies/hitl_hgd_unstack.pt", "policy_dir")
    assert CONTROLLERS.get("hitl_oracle").checkpoint_request(
        make_controller("hitl_oracle").config, "unstack") is None
