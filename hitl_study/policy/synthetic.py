"""Seeded synthetic demonstrations: coloured boxes whose pose sets the gripper's orientation.

For tests and benchmarks while the simulator's recorder is not in use. Each episode puts a red and
a blue box at random positions and yaws on a grey table; the end effector moves from a start above
the table to above the red box while its orientation turns smoothly (slerp) from pointing straight
down to pointing down tilted towards the box with its yaw aligned to the box. Points are written in
the frame of a fixed camera looking at the table, with segmentation labels and centroids, exactly
as a recorder would write them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from hitl_study.policy.dataset import DemonstrationEpisode, write_demonstrations

GRIPPER, FOREARM, RED_BOX, BLUE_BOX = "gripper", "forearm_marker", "red_box", "blue_box"
LABELS = {1: GRIPPER, 2: FOREARM, 3: RED_BOX, 4: BLUE_BOX}  # 0 = table / background
TASK_OBJECTS = (RED_BOX, BLUE_BOX)
COLOURS = {0: (0.5, 0.5, 0.5), 1: (0.15, 0.15, 0.15), 2: (0.1, 0.8, 0.2), 3: (0.9, 0.1, 0.1),
           4: (0.1, 0.2, 0.9)}
CAMERA_EYE, CAMERA_TARGET = np.array([1.15, -0.45, 0.65]), np.array([0.45, 0.0, 0.02])
START = np.array([0.45, 0.0, 0.45])
SYNTHETIC_HZ = 30.0  # steps per second of the synthetic episodes (time_s)
POINTING_DOWN = Rotation.from_euler("xyz", [np.pi, 0.0, 0.0])


def camera_to_base() -> np.ndarray:
    """4x4 pose of the synthetic camera in the base frame (OpenCV axes: x right, y down, z forward)."""
    forward = CAMERA_TARGET - CAMERA_EYE
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([right, np.cross(forward, right), forward])
    pose[:3, 3] = CAMERA_EYE
    return pose


def _box_surface(rng, centre, yaw, size, n) -> np.ndarray:
    """``n`` points on the surface of an axis-aligned (then yawed) box."""
    half = np.asarray(size) / 2
    pts = rng.uniform(-half, half, size=(n, 3))
    axis = rng.integers(3, size=n)
    pts[np.arange(n), axis] = np.where(rng.random(n) < 0.5, -1, 1) * half[axis]
    return Rotation.from_euler("z", yaw).apply(pts) + centre


def _gripper_points(rng, rotation: Rotation, position, n) -> np.ndarray:
    """Two fingers and a palm in the tool frame (z = pointing axis), moved to the pose."""
    local = rng.uniform([-0.04, -0.01, -0.06], [0.04, 0.01, 0.0], size=(n, 3))
    local[: n // 3, 0] = rng.uniform(-0.045, -0.035, size=n // 3)  # left finger
    local[n // 3: 2 * n // 3, 0] = rng.uniform(0.035, 0.045, size=2 * n // 3 - n // 3)  # right finger
    return rotation.apply(local) + position


def synthetic_episode(rng: np.random.Generator, steps: int, points_per_step: int,
                      noise_m: float = 0.002) -> DemonstrationEpisode:
    """One episode (see the module docstring); all arrays as the recorder writes them."""
    red = np.array([rng.uniform(0.4, 0.7), rng.uniform(-0.25, 0.25), 0.03])
    blue = np.array([rng.uniform(0.4, 0.7), rng.uniform(-0.25, 0.25), 0.03])
    red_yaw, blue_yaw = rng.uniform(-np.pi / 2, np.pi / 2, size=2)
    goal_position = red + np.array([0.0, 0.0, 0.15])
    tilt = Rotation.from_euler("xy", [np.clip((red[1]) * 1.2, -0.4, 0.4), np.clip((0.55 - red[0]) * 1.5, -0.4, 0.4)])
    goal = tilt * Rotation.from_euler("z", red_yaw) * POINTING_DOWN
    s = 0.5 - 0.5 * np.cos(np.linspace(0.0, np.pi, steps))  # smooth progress 0 -> 1
    orientations = Slerp([0.0, 1.0], Rotation.concatenate([POINTING_DOWN, goal]))(s)
    positions = START + s[:, None] * (goal_position - START)
    pose = camera_to_base()
    base_to_cam_r, cam_origin = pose[:3, :3].T, pose[:3, 3]
    counts = {0: points_per_step // 2, 3: points_per_step // 8, 4: points_per_step // 8, 2: points_per_step // 16}
    counts[1] = points_per_step - sum(counts.values())
    cloud = np.empty((steps, points_per_step, 6), dtype=np.float32)
    labels = np.empty((steps, points_per_step), dtype=np.int16)
    centroids = {name: np.empty((steps, 3), dtype=np.float32) for name in LABELS.values()}
    for t in range(steps):
        rot, pos = orientations[t], positions[t]
        parts = {
            0: np.column_stack([rng.uniform(0.2, 0.9, counts[0]), rng.uniform(-0.45, 0.45, counts[0]),
                                np.zeros(counts[0])]),
            3: _box_surface(rng, red, red_yaw, (0.08, 0.05, 0.06), counts[3]),
            4: _box_surface(rng, blue, blue_yaw, (0.06, 0.06, 0.06), counts[4]),
            1: _gripper_points(rng, rot, pos, counts[1]),
            2: rot.apply(rng.normal(0, 0.01, (counts[2], 3)) + [0.0, 0.0, -0.14]) + pos,
        }
        row = 0
        for label, xyz in parts.items():
            xyz = xyz + rng.normal(0.0, noise_m, xyz.shape)
            cam = (xyz - cam_origin) @ base_to_cam_r.T
            k = len(xyz)
            cloud[t, row:row + k, :3] = cam
            cloud[t, row:row + k, 3:] = np.clip(np.asarray(COLOURS[label]) + rng.normal(0, 0.03, (k, 3)), 0, 1)
            labels[t, row:row + k] = label
            if label in LABELS:
                centroids[LABELS[label]][t] = cam.mean(axis=0)
            row += k
    quats = orientations.as_quat()  # xyzw
    gripper = np.where(s > 0.8, 1.0 - (s - 0.8) / 0.2, 1.0).astype(np.float32)
    joints = np.tile(np.radians([0.1, 65, -179.9, -120, 0, 100, 90]), (steps, 1)).astype(np.float32)
    joints[:, 0] += s * red[1]
    return DemonstrationEpisode(point_cloud=cloud, ee_position=positions.astype(np.float32),
                                ee_quaternion=quats.astype(np.float32), gripper=gripper,
                                joint_positions=joints, centroids=centroids, point_labels=labels,
                                time_s=(np.arange(steps) / SYNTHETIC_HZ).astype(np.float32))


def make_synthetic_demonstrations(path: str | Path, n_episodes: int = 1, steps_per_episode: int = 256,
                                  points_per_step: int = 4096, seed: int = 0,
                                  overwrite: bool = False) -> Path:
    """Write ``n_episodes`` seeded synthetic episodes as a demonstration dataset.

    Parameters
    ----------
    path : str or Path
        The ``.zarr`` directory.
    n_episodes, steps_per_episode, points_per_step : int
    seed : int
        Same seed, same dataset (bit for bit, apart from ``created_at``).
    overwrite : bool

    Returns
    -------
    Path

    Notes
    -----
    Prompts: ``gripper``, ``forearm_marker``, ``red_box``, ``blue_box`` (the task objects); point
    labels 0 (table) to 4 as :data:`LABELS`. The target orientation is a function of the red box's
    pose and the progress along the approach, which the end-effector position reveals.
    """
    rng = np.random.default_rng(seed)
    episodes = (synthetic_episode(rng, steps_per_episode, points_per_step) for _ in range(n_episodes))
    provenance = {"task": "synthetic_box_approach", "seed": seed, "source": "synthetic",
                  "episodes": n_episodes, "steps_per_episode": steps_per_episode}
    return write_demonstrations(path, episodes, provenance, task_objects=TASK_OBJECTS,
                                point_label_prompts=LABELS, camera_to_base=camera_to_base(),
                                overwrite=overwrite)
