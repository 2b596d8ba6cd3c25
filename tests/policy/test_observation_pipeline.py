"""HITL-D's observation in a real scene: training and run time agree, the table and the arm are gone,
the wrist's orientation does not reach the policy, and the stage-1 targets sit far from the seam."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from hitl_study.control.policy_source import ColourCloudView, PolicySource, PolicySourceConfig, policy_camera
from hitl_study.operators.demonstrator import DemoStep
from hitl_study.policy import keys as K
from hitl_study.policy.dataset import load_demonstrations, write_demonstrations
from hitl_study.policy.evaluation import points_per_prompt
from hitl_study.policy.modeling import DiffusionPolicy, reference_matrix
from hitl_study.policy.observations import step_observation
from hitl_study.policy.presets import make_config
from hitl_study.policy.rotations import (
    geodesic_angle_deg,
    quaternion_to_matrix,
    seam_distance_deg,
    seam_free_reference,
)
from hitl_study.sim.camera import STUDY_CAMERA
from hitl_study.sim.robot import HOME_DEG
from hitl_study.sim.scene import TaskScene
from hitl_study.workflows.recording import RECORD_CAMERA, _Capture, dataset_attrs

STAGE1_OBJECTS = {"unstack": ("red_cube", "green_cube", "blue_cube", "plate"),
                  "screwdriver": ("screwdriver", "cylinder"), "shape_match": ("cross", "shape_box")}


def _stored(scene: TaskScene, path) -> dict:
    """The scene's current frame as the recorder stores it, read back as one training step."""
    capture = _Capture(scene, np.array([0]))
    state = scene.robot_state()
    capture(scene, DemoStep(0.0, state.ee_position, state.ee_quaternion, state.gripper_opening,
                            np.zeros(3), np.zeros(3), 0.0))
    write_demonstrations(path, [capture.episode(capture.max_rows)], {"task": scene.task_name, "seed": 0,
                                                                      "source": "test"}, **dataset_attrs(scene))
    demos = load_demonstrations(path)
    arrays = demos.steps(np.array([0]))
    step = {K.POINT_CLOUD: arrays[K.POINT_CLOUD][0], K.EE_POSITION: arrays[K.EE_POSITION][0],
            K.POINT_LABELS: arrays[K.POINT_LABELS][0], K.CENTROIDS: {p: c[0] for p, c in arrays[K.CENTROIDS].items()}}
    return {"demos": demos, "step": step}


def _policy(config) -> DiffusionPolicy:
    """An untrained policy with fitted normalisers: a fixed function of the observation."""
    torch.manual_seed(0)
    policy = DiffusionPolicy(config).eval()
    policy.state_normalizer.fit(torch.tensor([[0.2, -0.4, 0.0], [0.8, 0.4, 0.6]]))
    policy.action_normalizer.fit(torch.tensor([[-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]]))
    return policy


def _run_time(policy, scene) -> tuple[PolicySource, dict]:
    source = PolicySource(PolicySourceConfig(), "hitl_d", ColourCloudView())
    source.bind(scene, checkpoint=policy)
    return source, source.observe(source.capture(scene.robot_state()))


@pytest.fixture(scope="module")
def recorded_scene(tmp_path_factory):
    scene = TaskScene("screwdriver", seed=0, camera=RECORD_CAMERA)
    yield scene, _stored(scene, tmp_path_factory.mktemp("frame") / "one.zarr")
    scene.close()


def test_stored_frame_gives_the_run_time_observation(recorded_scene):
    scene, stored = recorded_scene
    config = make_config("hitl_d")
    train_obs = step_observation(config, stored["step"], stored["demos"])
    policy = _policy(config)
    _, run_obs = _run_time(policy, scene)
    np.testing.assert_allclose(train_obs[K.OBS_POINT_CLOUD], run_obs[K.OBS_POINT_CLOUD], atol=1e-5)
    np.testing.assert_allclose(train_obs[K.OBS_STATE], run_obs[K.OBS_STATE], atol=1e-6)
    # a study scene renders at 160x120: the controller observes through its own camera at the
    # checkpoint's size and gets the same observation
    study = TaskScene("screwdriver", seed=0, camera=STUDY_CAMERA)
    try:
        _, study_obs = _run_time(policy, study)
    finally:
        study.close()
    np.testing.assert_allclose(study_obs[K.OBS_POINT_CLOUD], train_obs[K.OBS_POINT_CLOUD], atol=1e-5)


def test_crop_leaves_at_least_100_points_on_each_task_object(tmp_path):
    config = make_config("hitl_d")
    for task, objects in STAGE1_OBJECTS.items():
        scene = TaskScene(task, seed=0, camera=RECORD_CAMERA)
        try:
            stored = _stored(scene, tmp_path / f"{task}.zarr")
        finally:
            scene.close()
        counts = points_per_prompt(config, stored["demos"], [0], every=1)
        for name in ("robot", "gripper", "forearm_marker"):
            assert counts[name]["mean"] == 0, (task, name)
        for name in objects:
            assert counts[name]["min"] >= 100 and counts[name]["distinct_mean"] >= 100, (task, name, counts)


def _sampled_from(config, raw: dict) -> set:
    """The base-frame points the observation is sampled from (finite, self-filtered, cropped)."""
    cloud = raw["cloud"]
    keep = np.isfinite(cloud[:, :3]).all(axis=1)
    if config.self_filter:
        keep &= ~raw["robot_mask"]
    inside = np.all((cloud[:, :3] >= config.crop_min) & (cloud[:, :3] <= config.crop_max), axis=1)
    return set(map(tuple, np.round(cloud[keep & inside, :3], 6)))


@pytest.mark.parametrize("task", ["shape_match", "screwdriver", "unstack"])
def test_wrist_turned_30_deg_gives_the_same_target(task):
    """The copy shortcut is closed at the input: the policy never sees the arm.

    A policy trained in seconds cannot be relied on to show whether it copies, so the test pins
    down the property that removes the shortcut: the scene rendered again with the last joint
    turned 30 deg gives the same observation (up to the few object points the turned gripper
    hides or reveals from the camera, at most 1 %), hence the same target. Without the
    self-filter more than a tenth of the points it samples from move with the wrist: what a
    policy could copy.
    """
    scene = TaskScene(task, seed=0, camera=STUDY_CAMERA)
    try:
        filtered, unfiltered = make_config("hitl_d"), make_config("hitl_d", self_filter=False)
        policy = _policy(filtered)
        source, before = _run_time(policy, scene)
        raw_before = source.capture(scene.robot_state())
        q0 = scene.robot_state().ee_quaternion
        scene.world.robot.reset_home((*HOME_DEG[:6], HOME_DEG[6] + 30.0))
        state = scene.robot_state()
        turn = geodesic_angle_deg(quaternion_to_matrix(q0), quaternion_to_matrix(state.ee_quaternion))
        assert turn == pytest.approx(30.0, abs=0.1)
        raw_after = source.capture(state)
        after = source.observe(raw_after)
        np.testing.assert_allclose(after[K.OBS_STATE], before[K.OBS_STATE], atol=1e-4)  # the tool's centre stays
        pool = [_sampled_from(filtered, r) for r in (raw_before, raw_after)]
        assert len(pool[0] ^ pool[1]) <= 0.01 * len(pool[0])  # the few the gripper's shadow hides or reveals
        if task == "shape_match":  # nothing of the scene lies behind the gripper: identical
            np.testing.assert_array_equal(after[K.OBS_POINT_CLOUD], before[K.OBS_POINT_CLOUD])
        assert geodesic_angle_deg(policy.predict(before), policy.predict(after)) < 5.0
        arm = [_sampled_from(unfiltered, r) for r in (raw_before, raw_after)]
        assert len(arm[0] ^ arm[1]) > 0.1 * len(arm[0])  # with the arm in view the wrist shows
    finally:
        scene.close()


@pytest.mark.parametrize("layout", [0, 1, 2])
def test_stage1_targets_sit_far_from_the_euler_seam(layout):
    """The plans' target orientations and the home pose, in the policy's convention ``R_ref^T R``."""
    targets = []
    for task in STAGE1_OBJECTS:
        scene = TaskScene(task, seed=layout, camera=STUDY_CAMERA)
        try:
            home = scene.robot_state().ee_quaternion
            targets = [home] + [ph.target_quaternion for ph in scene.plan() if ph.target_quaternion is not None]
        finally:
            scene.close()
        matrices = quaternion_to_matrix(np.asarray(targets, dtype=float))
        ref = seam_free_reference(matrices)
        assert seam_distance_deg(ref.T @ matrices).min() >= 20.0, task
        if task == "screwdriver":  # in base-frame Euler angles the upright handle is on the seam
            assert seam_distance_deg(matrices).min() < 8.0
        config = dataclasses.replace(make_config("hitl_d"),
                                     euler_reference=tuple(Rotation.from_matrix(ref).as_quat()))
        np.testing.assert_allclose(reference_matrix(config), ref, atol=1e-9)


@pytest.mark.parametrize("task", ["screwdriver", "unstack", "pour"])
def test_leaving_out_what_the_crop_discards_changes_no_observation(task):
    # the policy's camera leaves the table out of its images (sim/scene.py bodies_below); the
    # observations must be those of the full image, bit for bit, as the arm moves
    from hitl_study.types import TwistCommand

    policy = _policy(make_config("hitl_d"))
    scene = TaskScene(task, seed=0, camera=STUDY_CAMERA)
    try:
        source, _ = _run_time(policy, scene)
        assert scene.world.table in scene.bodies_below(policy.config.crop_min[2])
        for k in range(4):
            for _ in range(6):
                scene.step(TwistCommand(linear=np.array([0.03, -0.02 * k, -0.03]),
                                        angular=np.array([0.2, 0.0, -0.3])))
            state = scene.robot_state()
            left_out = source.observe(source.capture(state))
            camera = policy_camera(scene, policy.config.camera_size) or scene.camera
            full = source.view.capture(camera.point_cloud(camera.render(), in_base=True),
                                       {"t0": 0.0, "ee_position": np.asarray(state.ee_position)})
            reference = source.observe(full)
            for key in (K.OBS_POINT_CLOUD, K.OBS_STATE):
                assert np.array_equal(left_out[key], reference[key]), (task, k, key)
    finally:
        scene.close()
