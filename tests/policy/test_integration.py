"""record-demos -> train -> hitl_d controller in a real TaskScene (a tiny policy, a short episode)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
import zarr
from scipy.spatial.transform import Rotation
from typer.testing import CliRunner

from hitl_study.cli import app, main
from hitl_study.control import PolicySource, SharedOrientationController
from hitl_study.devices.base import InputDevice
from hitl_study.errors import UserInputError
from hitl_study.policy.checkpoint import load_policy
from hitl_study.policy.configuration import EncoderConfig, UNetConfig
from hitl_study.policy.presets import make_config
from hitl_study.policy.training import train
from hitl_study.sim.scene import TaskScene
from hitl_study.registry import controller_config
from hitl_study.types import DeviceState
from hitl_study.workflows.checkpoints import bind_controller, locate_checkpoint
from hitl_study.workflows.recording import (
    check_replay,
    choose_frames,
    drive_with_device,
    record_demonstrations,
)

TASK = "screwdriver"  # the scripted demonstrator succeeds on its seed 0 in ~27 s of sim time
FRAMES = 16


def _tiny_config(method: str):
    """The fast preset of ``method``, shrunk so a few training steps take seconds."""
    config = make_config(method, "fast")
    return dataclasses.replace(
        config, encoder=EncoderConfig(hidden_dims=(16, 32), out_dim=32),
        unet=dataclasses.replace(config.unet, down_dims=(32, 64)),
        training=dataclasses.replace(config.training, batch_size=8, warmup_steps=2))


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("demos") / "demos.zarr"
    result = CliRunner().invoke(app, ["record-demos", TASK, "--episodes", "1", "--out", str(path),
                                      "--frames", str(FRAMES), "--seed", "0"])
    assert result.exit_code == 0, result.output
    assert "every replay matched its first pass" in result.output
    return path


@pytest.fixture(scope="module")
def checkpoint(recorded, tmp_path_factory):
    torch.set_num_threads(1)
    out = tmp_path_factory.mktemp("policies") / f"hitl_d_{TASK}.pt"
    result = train(_tiny_config("hitl_d"), recorded, out, steps=20, show_progress=False)
    assert result.frames == FRAMES and result.steps == 20
    return out


def test_recorded_dataset_has_the_documented_arrays(recorded):
    root = zarr.open_group(str(recorded), mode="r")
    data = root["data"]
    n_rows = data["point_cloud"].shape[1]  # the largest frame's points without the table
    assert 5_000 < n_rows < 320 * 240 // 3
    assert data["point_cloud"].shape == (FRAMES, n_rows, 6)
    assert data["time_s"].shape == (FRAMES,) and np.all(np.diff(data["time_s"][:]) > 0)
    assert data["point_labels"].shape == (FRAMES, n_rows)
    for name, shape in (("ee_position", (3,)), ("ee_quaternion", (4,)), ("gripper", ()),
                        ("joint_positions", (7,))):
        assert data[name].shape == (FRAMES, *shape)
    assert sorted(data["centroids"].array_keys()) == ["cylinder", "forearm_marker", "gripper", "screwdriver"]
    attrs = dict(root.attrs)
    prov = attrs["provenance"]
    assert prov["task"] == TASK and prov["source"] == "simulated" and prov["seeds"] == [0]
    assert prov["frames"] == FRAMES and prov["ticks"][0] > 300
    assert attrs["task_objects"] == ["screwdriver", "cylinder"]
    assert attrs["point_label_prompts"]["1"] == "robot" and attrs["point_label_prompts"]["2"] == "gripper"
    assert prov["camera"] == {"width": 320, "height": 240}
    assert root["meta"]["episode_ends"][:].tolist() == [FRAMES]
    cloud = data["point_cloud"][0]
    valid = np.isfinite(cloud[:, 0])
    assert valid.sum() > 5_000 and np.isnan(cloud[~valid]).all()  # NaN padding after the points
    assert valid[:valid.sum()].all()
    assert (cloud[valid, 2] > 0.2).all()  # camera frame: depth along +z, beyond the near plane
    # centroids are the camera-frame mean of the labelled points
    labels = data["point_labels"][0]
    gripper = cloud[labels == 2, :3].mean(axis=0)
    np.testing.assert_allclose(data["centroids"]["gripper"][0], gripper, atol=1e-5)
    # camera_to_base maps the gripper centroid next to the stored end-effector position
    pose = np.asarray(attrs["camera_to_base"])
    in_base = pose[:3, :3] @ gripper + pose[:3, 3]
    assert np.linalg.norm(in_base - data["ee_position"][0]) < 0.1


def test_choose_frames_and_replay_check():
    assert choose_frames(10, 4).tolist() == [0, 3, 6, 9]
    assert choose_frames(3, 16).tolist() == [0, 1, 2]
    a = np.zeros((5, 3))
    check_replay(a, a.copy(), 0)
    b = a.copy()
    b[3, 1] = 1e-9
    with pytest.raises(RuntimeError, match="diverged"):
        check_replay(a, b, 7)


def _bound(name: str, scene: TaskScene, **params) -> SharedOrientationController:
    """The controller ``name`` bound to ``scene`` as a session binds it (checkpoint from disk)."""
    controller_type, config = controller_config(name, params)
    controller = controller_type(config)
    bind_controller(controller, controller_type, scene)
    return controller


def test_zero_input_holds_position_while_the_policy_rotates(checkpoint):
    torch.set_num_threads(1)
    scene = TaskScene(TASK, seed=0)
    try:
        controller = _bound("hitl_d", scene, checkpoint=str(checkpoint))
        assert isinstance(controller.source, PolicySource) and controller.source.method == "hitl_d"
        assert controller.n_modes == 1
        controller.reset()
        start = scene.robot_state()
        r0 = Rotation.from_quat(start.ee_quaternion)
        policy = load_policy(checkpoint)
        idle = DeviceState.idle()
        for _ in range(300):  # 10 s at 30 Hz
            cmd = controller.step(idle, scene.robot_state())
            assert np.all(np.asarray(cmd.linear) == 0.0)  # the policy never translates
            scene.step(cmd)
        end = scene.robot_state()
        moved = np.linalg.norm(end.ee_position - start.ee_position)
        rotated = np.degrees((Rotation.from_quat(end.ee_quaternion) * r0.inv()).magnitude())
        assert moved <= 0.005, moved  # the arm rotates in place within 5 mm (docs/simulation.md)
        assert rotated > 2.0, rotated
        assert controller.mode_switches == 0
        # by default queried every 10 ticks (30 Hz / 3 Hz, the thesis' rate), the held target's
        # latency logged per tick
        assert len(controller.source.query_latencies_s) == 30
        assert len(controller.latencies_s) == 300 and np.isfinite(controller.latencies_s).all()
        # the target it steers to is the policy's prediction for the scene as it was at the last query
        assert np.median(controller.source.query_latencies_s) < 1.0
        assert policy.config.method == "hitl_d"
    finally:
        scene.close()


def test_missing_checkpoint_is_one_line(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    scene = TaskScene("shape_match", seed=0)
    try:
        with pytest.raises(UserInputError) as info:
            _bound("hitl_d", scene, policy_dir="nowhere")
    finally:
        scene.close()
    message = str(info.value)
    assert "\n" not in message
    assert str(tmp_path / "nowhere" / "hitl_d_shape_match.pt") in message
    assert "hitl-study train-all" in message


def test_wrong_method_checkpoint_is_refused(checkpoint):
    scene = TaskScene(TASK, seed=0)
    try:
        with pytest.raises(UserInputError, match="a hitl_d policy; hitl_hgd needs a hitl_hgd one"):
            _bound("hitl_hgd", scene, checkpoint=str(checkpoint))
    finally:
        scene.close()


def test_relative_checkpoint_falls_back_to_the_repository(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    controller_type, config = controller_config("hitl_d", {"checkpoint": "pyproject.toml"})
    request = controller_type.checkpoint_request(config, TASK)
    assert locate_checkpoint(request).name == "pyproject.toml"
    assert locate_checkpoint(request).parent != tmp_path


class ScriptedPad(InputDevice):
    """A pad whose readings are a fixed script (what a person's pad would report)."""

    name = "scripted"

    def __init__(self, readings: list[DeviceState]) -> None:
        super().__init__()
        self.readings = readings
        self.i = 0

    def _open(self) -> None:
        self.i = 0

    def _close(self) -> None:
        self.i = 0

    def _read(self) -> DeviceState:
        reading = self.readings[min(self.i, len(self.readings) - 1)]
        self.i += 1
        return reading


def test_gamepad_path_replays_the_logged_readings():
    up_turn = DeviceState(axes={"z": 0.8, "rx": 0.5})
    pad = ScriptedPad([up_turn] * 20 + [DeviceState(axes={"y": 0.6})] * 20).start()
    scene = TaskScene(TASK, seed=0)
    try:
        readings, success, positions = drive_with_device(scene, 0, pad, timeout_s=40 / 30)
        assert len(readings) == 40 and not success
        assert np.linalg.norm(positions[-1] - positions[0]) > 0.01  # the pad moved the tool
        seen = []
        replay, _, replay_positions = drive_with_device(
            scene, 0, iter(readings), timeout_s=40 / 30, on_step=lambda s, step: seen.append(step.axes))
        check_replay(np.asarray(positions), np.asarray(replay_positions), 0)
        assert len(seen) == 40
    finally:
        scene.close()
    # a demonstration that never succeeds is not kept: a clear error, nothing written
    with pytest.raises(UserInputError, match="only 0 of 1 episodes succeeded"):
        record_demonstrations(TASK, "/nonexistent/never.zarr", 1, source="gamepad", device=pad.start(),
                              max_attempts=1, timeout_s=0.5, show_progress=False)


def test_gamepad_without_joystick_is_a_clear_error(monkeypatch, tmp_path, capsys):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    code = main(["record-demos", TASK, "--episodes", "1", "--out", str(tmp_path / "d.zarr"),
                 "--input", "gamepad"])
    err = capsys.readouterr().err
    assert code == 2
    assert "not available here: no joystick" in err and err.strip().count("\n") == 0


def test_hgd_policy_from_recorded_demonstrations_drives_hitl_hgd(recorded, tmp_path):
    """HITL-HGD end to end: segmented cloud + constraint vector from a recording, a tiny policy,
    then the hitl_hgd controller in the live scene (segmentation by prompt, centroids)."""
    torch.set_num_threads(1)
    out = tmp_path / f"hitl_hgd_{TASK}.pt"
    result = train(_tiny_config("hitl_hgd"), recorded, out, steps=10, show_progress=False)
    assert result.frames == FRAMES
    policy = load_policy(out)
    assert policy.config.method == "hitl_hgd"
    assert list(policy.config.task_objects) == ["screwdriver", "cylinder"]
    scene = TaskScene(TASK, seed=0)
    try:
        controller = _bound("hitl_hgd", scene, checkpoint=str(out))
        controller.reset()
        start = scene.robot_state()
        idle = DeviceState.idle()
        for _ in range(90):  # 3 s at 30 Hz
            cmd = controller.step(idle, scene.robot_state())
            assert np.all(np.asarray(cmd.linear) == 0.0)
            scene.step(cmd)
        end = scene.robot_state()
        assert np.linalg.norm(end.ee_position - start.ee_position) <= 0.002
        assert controller.mode_switches == 0
        assert len(controller.source.query_latencies_s) == 9  # 90 ticks at 30 Hz / 3 Hz
        assert np.isfinite(controller.latencies_s).all() and all(controller.targets_used)
    finally:
        scene.close()
