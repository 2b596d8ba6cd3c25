"""The demonstration format, subsampling, and step -> observation/action conversion."""

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hitl_study.errors import UserInputError
from hitl_study.policy import keys as K
from hitl_study.policy.dataset import (
    DemonstrationEpisode, load_demonstrations, subsample_indices, write_demonstrations,
)
from hitl_study.policy.observations import (
    build_training_set, hitl_d_observation, hitl_hgd_observation, pose_action, resolve_task_objects,
    step_observation,
)
from hitl_study.policy.presets import make_config
from hitl_study.policy.synthetic import TASK_OBJECTS, make_synthetic_demonstrations, synthetic_episode


def _episode(t=5, n=40, seed=0, labels=True):
    rng = np.random.default_rng(seed)
    return DemonstrationEpisode(
        point_cloud=rng.normal(size=(t, n, 6)).astype(np.float32),
        ee_position=rng.normal(size=(t, 3)), ee_quaternion=Rotation.random(t, random_state=seed).as_quat(),
        gripper=np.linspace(1, 0, t), joint_positions=rng.normal(size=(t, 7)),
        centroids={"gripper": rng.normal(size=(t, 3)), "cube": rng.normal(size=(t, 3))},
        point_labels=rng.integers(0, 3, size=(t, n)) if labels else None,
    )


def test_write_and_load_round_trip(tmp_path):
    eps = [_episode(5, seed=0), _episode(7, seed=1)]
    path = write_demonstrations(tmp_path / "d.zarr", iter(eps), {"task": "t", "seed": 4, "source": "test"},
                                task_objects=("cube",), point_label_prompts={1: "gripper", 2: "cube"})
    demos = load_demonstrations(path)
    assert demos.n_episodes == 2 and demos.n_steps == 12
    np.testing.assert_array_equal(demos.episode_ends, [5, 12])
    assert demos.prompts == ["gripper", "cube"] and demos.task_objects == ["cube"]
    assert demos.point_label_prompts == {1: "gripper", 2: "cube"}
    prov = demos.attrs[K.ATTR_PROVENANCE]
    assert prov["seed"] == 4 and prov["source"] == "test" and "created_at" in prov and "package_version" in prov
    np.testing.assert_array_equal(demos.camera_to_base, np.eye(4))
    steps = demos.steps(np.array([5, 11]))
    np.testing.assert_allclose(steps[K.POINT_CLOUD][1], eps[1].point_cloud[6], rtol=1e-6)
    np.testing.assert_allclose(steps[K.CENTROIDS]["cube"][0], eps[1].centroids["cube"][0], rtol=1e-6)
    np.testing.assert_array_equal(steps[K.POINT_LABELS][0], eps[1].point_labels[0])
    assert demos.episode_slice(1) == slice(5, 12)
    assert demos.array(K.POINT_CLOUD).dtype == np.float32
    assert len(demos.content_hash()) == 64


def test_writer_rejects_bad_input(tmp_path):
    prov = {"task": "t", "seed": 0, "source": "test"}
    with pytest.raises(UserInputError, match="provenance lacks"):
        write_demonstrations(tmp_path / "a.zarr", [_episode()], {"task": "t"})
    bad = _episode()
    bad.ee_position = bad.ee_position[:, :2]
    with pytest.raises(UserInputError, match="ee_position must be"):
        write_demonstrations(tmp_path / "b.zarr", [bad], prov)
    with pytest.raises(UserInputError, match="points per step"):
        write_demonstrations(tmp_path / "c.zarr", [_episode(n=40), _episode(n=41)], prov)
    with pytest.raises(UserInputError, match="task objects"):
        write_demonstrations(tmp_path / "d.zarr", [_episode()], prov, task_objects=("mug",))
    renamed = _episode()
    renamed.centroids = {"grip/per": renamed.centroids["gripper"]}
    with pytest.raises(UserInputError, match="prompt name"):
        write_demonstrations(tmp_path / "e.zarr", [renamed], prov)
    write_demonstrations(tmp_path / "f.zarr", [_episode()], prov)
    with pytest.raises(UserInputError, match="already exists"):
        write_demonstrations(tmp_path / "f.zarr", [_episode()], prov)
    with pytest.raises(UserInputError, match="no such"):
        load_demonstrations(tmp_path / "nowhere.zarr")


def test_subsample_indices_even_and_per_episode():
    ends = np.array([1000, 1100, 1300])
    idx = subsample_indices(ends, 256)
    first = idx[idx < 1000]
    assert len(first) == 256 and first[0] == 0 and first[-1] == 999
    assert np.ptp(np.diff(first)) <= 1  # evenly spaced
    np.testing.assert_array_equal(idx[(idx >= 1000) & (idx < 1100)], np.arange(1000, 1100))  # short: all
    assert len(idx) == 256 + 100 + 200
    np.testing.assert_array_equal(subsample_indices(ends, 2, episodes=[2]), [1100, 1299])


def test_hitl_d_observation_crops_samples_and_centres():
    config = make_config("hitl_d", n_points=64, self_filter=False)
    rng = np.random.default_rng(0)
    inside = np.column_stack([rng.uniform(0.2, 0.6, (500, 3)), rng.uniform(0, 1, (500, 3))])
    outside = np.column_stack([np.full((300, 1), 5.0), rng.uniform(size=(300, 5))])  # x beyond the box
    nan_rows = np.full((10, 6), np.nan)
    obs = hitl_d_observation(config, np.concatenate([inside, outside, nan_rows]), [0.4, 0.1, 0.3])
    pts = obs[K.OBS_POINT_CLOUD]
    assert pts.shape == (64, 6) and pts.dtype == np.float32
    np.testing.assert_allclose(pts[:, :3].mean(axis=0), 0.0, atol=1e-6)
    assert np.ptp(pts[:, 0]) < 0.41  # only the cropped points (no x = 5 m outliers)
    np.testing.assert_allclose(obs[K.OBS_STATE], [0.4, 0.1, 0.3], rtol=1e-6)
    few = hitl_d_observation(config, inside[:10], [0, 0, 0])  # fewer points than asked: tiled
    assert few[K.OBS_POINT_CLOUD].shape == (64, 6)
    _, repeats = np.unique(few[K.OBS_POINT_CLOUD], axis=0, return_counts=True)
    assert len(repeats) == 10 and repeats.min() >= 6  # every point, each 6 or 7 times
    with pytest.raises(UserInputError, match="no points"):
        hitl_d_observation(config, outside, [0, 0, 0])


def test_hitl_d_table_plane_and_robot_points_are_dropped():
    config = make_config("hitl_d", n_points=64)
    rng = np.random.default_rng(1)
    table = np.column_stack([rng.uniform(0.2, 0.9, (900, 2)), np.zeros(900), np.full((900, 3), 0.5)])
    objects = np.column_stack([rng.uniform(0.4, 0.5, (100, 2)), rng.uniform(0.01, 0.05, 100), np.ones((100, 3))])
    robot = np.column_stack([rng.uniform(0.3, 0.6, (300, 3)), np.zeros((300, 3))])
    cloud = np.concatenate([table, objects, robot])
    mask = np.r_[np.zeros(1000, bool), np.ones(300, bool)]
    pts = hitl_d_observation(config, cloud, [0, 0, 0], mask)[K.OBS_POINT_CLOUD]
    np.testing.assert_array_equal(pts[:, 3:], 1.0)  # only the objects' (white) points are left
    with pytest.raises(UserInputError, match="robot's point mask"):
        hitl_d_observation(config, cloud, [0, 0, 0])


def test_fast_preset_pre_samples_before_fps_and_is_seeded():
    config = make_config("hitl_d", n_points=64, fps_input_max=128, self_filter=False)
    cloud = np.column_stack([np.random.default_rng(2).uniform(0.2, 0.6, (5000, 3)), np.zeros((5000, 3))])
    a = hitl_d_observation(config, cloud, [0, 0, 0], seed=3)[K.OBS_POINT_CLOUD]
    b = hitl_d_observation(config, cloud, [0, 0, 0], seed=3)[K.OBS_POINT_CLOUD]
    c = hitl_d_observation(config, cloud, [0, 0, 0], seed=4)[K.OBS_POINT_CLOUD]
    assert a.shape == (64, 6)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_hgd_constraint_vector_on_a_constructed_scene():
    config = make_config("hitl_hgd", n_points=32, task_objects=("cup", "plate"))
    gripper, forearm = np.array([0.5, 0.0, 0.3]), np.array([0.5, 0.0, 0.45])  # pointing straight down
    cup, plate = np.array([0.5, 0.0, 0.0]), np.array([0.8, 0.0, 0.3])  # right below / level to the side
    pts = np.random.default_rng(1).normal(size=(100, 3))
    obs = hitl_hgd_observation(config, pts, {"gripper": gripper, "forearm_marker": forearm, "cup": cup,
                                             "plate": plate})
    state = obs[K.OBS_STATE]
    np.testing.assert_allclose(state[:6], [0, 0, -0.3, 0.3, 0, 0], atol=1e-6)
    # cup straight ahead: error 0; plate at 90 deg: |(0,0,1) - (-1,0,0)| = sqrt 2
    np.testing.assert_allclose(state[6:], [0.0, np.sqrt(2)], atol=1e-6)
    assert obs[K.OBS_POINT_CLOUD].shape == (32, 3)
    with pytest.raises(UserInputError, match="no centroid"):
        hitl_hgd_observation(config, pts, {"gripper": gripper, "forearm_marker": forearm, "cup": cup})


def test_pose_action_conventions():
    q = Rotation.from_euler("xyz", [[np.pi - 0.01, 0.2, -0.3], [0.1, -0.2, 2.0]]).as_quat()
    euler = pose_action(make_config("hitl_d"), q)
    np.testing.assert_allclose(euler, [[np.pi - 0.01, 0.2, -0.3], [0.1, -0.2, 2.0]], atol=1e-6)
    six = pose_action(make_config("hitl_hgd", task_objects=("a",)), q)
    m = Rotation.from_quat(q).as_matrix()
    np.testing.assert_allclose(six, np.concatenate([m[:, :, 0], m[:, :, 1]], axis=1), atol=1e-6)


def test_synthetic_demonstrations_are_seeded_and_convert(tmp_path):
    a = synthetic_episode(np.random.default_rng(5), 8, 200)
    b = synthetic_episode(np.random.default_rng(5), 8, 200)
    np.testing.assert_array_equal(a.point_cloud, b.point_cloud)
    path = make_synthetic_demonstrations(tmp_path / "s.zarr", n_episodes=2, steps_per_episode=20,
                                         points_per_step=400, seed=2)
    demos = load_demonstrations(path)
    assert demos.task_objects == list(TASK_OBJECTS)
    # centroids are stored in the camera frame: back in base frame the gripper's is near the EE
    step = demos.steps(np.array([0]))
    pose = demos.camera_to_base
    grip = step[K.CENTROIDS]["gripper"][0] @ pose[:3, :3].T + pose[:3, 3]
    assert np.linalg.norm(grip - step[K.EE_POSITION][0]) < 0.05
    hgd = resolve_task_objects(make_config("hitl_hgd", n_points=64, training={"subsample_steps": 10}), demos)
    assert hgd.task_objects == TASK_OBJECTS
    data = build_training_set(hgd, demos, show_progress=False)
    assert data[K.OBS_POINT_CLOUD].shape == (20, 64, 3) and data[K.OBS_STATE].shape == (20, 8)
    assert data[K.ACTION].shape == (20, 6)
    one = {K.POINT_CLOUD: step[K.POINT_CLOUD][0], K.EE_POSITION: step[K.EE_POSITION][0],
           K.CENTROIDS: {p: c[0] for p, c in step[K.CENTROIDS].items()}}
    with pytest.raises(UserInputError, match="point_labels"):
        step_observation(hgd, one, demos)


def test_label_lead_is_the_orientation_that_far_ahead(one_demo):
    from hitl_study.policy.modeling import action_to_matrix
    from hitl_study.policy.rotations import geodesic_angle_deg, quaternion_to_matrix

    from .conftest import tiny_config

    demos = load_demonstrations(one_demo)  # 64 steps at 30 Hz (time_s)
    quats = np.asarray(demos.array(K.EE_QUATERNION)[:])
    config = tiny_config("hitl_d", label_lead_s=0.5)  # 15 steps ahead
    data = build_training_set(config, demos, show_progress=False)
    ahead = quaternion_to_matrix(quats[np.minimum(data["index"] + 15, 63)])
    assert geodesic_angle_deg(action_to_matrix(config, data[K.ACTION]), ahead).max() < 1e-3
    own = build_training_set(tiny_config("hitl_d"), demos, show_progress=False)
    assert geodesic_angle_deg(action_to_matrix(config, own[K.ACTION]), ahead).max() > 1.0
    no_times = tmp_copy_without_time(one_demo)
    with pytest.raises(UserInputError, match="time_s"):
        build_training_set(config, load_demonstrations(no_times), show_progress=False)


def tmp_copy_without_time(path):
    """A copy of a dataset without ``data/time_s`` (as recorded before the lead existed)."""
    import shutil
    import tempfile

    copy = Path(tempfile.mkdtemp()) / "no_time.zarr"
    shutil.copytree(path, copy)
    shutil.rmtree(copy / "data" / "time_s")
    return copy


def test_a_lead_of_one_over_the_gain_tracks_a_demonstration_best(tmp_path):
    """The law is a first-order lag of 1/K = 0.7 s: fed the orientation 0.7 s ahead it keeps up."""
    import math

    from hitl_study.policy.evaluation import lead_tracking_error

    path = make_synthetic_demonstrations(tmp_path / "slow.zarr", n_episodes=1, steps_per_episode=300,
                                         points_per_step=50, seed=3)  # a 10 s turn
    figures = lead_tracking_error(load_demonstrations(path), [0], [0.0, 0.35, 0.7, 1.0, 2.0], gain=1.43,
                                  dead_band_rad=math.radians(0.5), caps=(0.5, 0.3, 0.5))
    medians = {lead: f["median_deg"] for lead, f in figures.items()}
    assert min(medians, key=medians.get) == "0.7"
    assert medians["0.7"] < 1.0 < 5.0 < medians["0"]  # measured 0.52 vs 5.89 deg


def test_checksums_are_written_and_a_version_1_dataset_still_loads(tmp_path):
    import zarr

    path = write_demonstrations(tmp_path / "d.zarr", [_episode(5), _episode(3, seed=1)],
                                {"task": "t", "seed": 0, "source": "test"})
    demos = load_demonstrations(path)
    sums = demos.attrs[K.ATTR_CHECKSUMS]
    assert demos.attrs[K.ATTR_FORMAT_VERSION] == 2
    assert set(sums) == {"data/point_cloud", "data/point_labels", "data/ee_position", "data/ee_quaternion",
                         "data/gripper", "data/joint_positions", "data/centroids/gripper",
                         "data/centroids/cube", "meta/episode_ends"}
    import hashlib
    assert sums["meta/episode_ends"] == hashlib.sha256(np.array([5, 8], dtype=np.int64).tobytes()).hexdigest()
    root = zarr.open_group(str(path), mode="r+")  # as written before checksums existed
    root.attrs.update({K.ATTR_FORMAT_VERSION: 1})
    del root.attrs[K.ATTR_CHECKSUMS]
    assert load_demonstrations(path).n_steps == 8
    root.attrs.update({K.ATTR_FORMAT_VERSION: 2})
    with pytest.raises(UserInputError, match="has no per-array checksums"):
        load_demonstrations(path)


def test_a_failed_write_leaves_no_dataset_and_keeps_the_one_it_would_replace(tmp_path):
    prov = {"task": "t", "seed": 0, "source": "test"}

    def episodes(bad_second: bool):
        yield _episode(5)
        second = _episode(3, seed=1)
        if bad_second:
            second.gripper = second.gripper[:2]
        yield second

    target = tmp_path / "d.zarr"
    with pytest.raises(UserInputError, match="episode 1: gripper"):
        write_demonstrations(target, episodes(True), prov)
    assert list(tmp_path.iterdir()) == []  # neither a half dataset nor its temporary sibling
    write_demonstrations(target, episodes(False), prov)
    before = load_demonstrations(target).attrs[K.ATTR_CHECKSUMS]
    with pytest.raises(UserInputError, match="episode 1: gripper"):
        write_demonstrations(target, episodes(True), prov, overwrite=True)
    assert load_demonstrations(target).attrs[K.ATTR_CHECKSUMS] == before
    write_demonstrations(target, [_episode(4, seed=2)], prov, overwrite=True)
    assert load_demonstrations(target).n_steps == 4
    assert [p.name for p in tmp_path.iterdir()] == ["d.zarr"]
