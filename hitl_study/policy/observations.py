"""From a recorded (or live) step to each policy's observation, and from a pose to its action.

(``fps_input_max``, fast presets only: first a seeded random subset of at most that many points;
from a stored step it is drawn from the raw rows, before the crop.)

HITL-D
    crop box (base frame) -> farthest point sampling to ``n_points`` of xyz+rgb -> xyz centred;
    state = end-effector xyz; action = extrinsic xyz Euler angles of the end-effector orientation.
HITL-HGD
    the points labelled with a task-object or gripper prompt -> voxel grid + FPS to ``n_points`` ->
    xyz centred; state = constraint vector (centroid differences gripper -> each task object, then
    the alignment error per object); action = 6-D rotation (first two columns).

Down-sampling, centroids and the constraint vector are :mod:`hitl_study.perception`'s functions.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from rich.progress import Progress

from hitl_study.errors import UserInputError
from hitl_study.perception import constraint_vector, crop_box, farthest_point_sample, hgd_downsample
from hitl_study.policy import keys as K
from hitl_study.policy.configuration import HITL_D, HITL_HGD, HitlDConfig, HitlHgdConfig, PolicyConfig
from hitl_study.policy.dataset import Demonstrations, subsample_indices
from hitl_study.policy.modeling import matrix_to_action
from hitl_study.policy.rotations import quaternion_to_matrix


def _to_count(points: np.ndarray, n: int, seed: int) -> np.ndarray:
    """Exactly ``n`` rows: FPS when there are more, seeded repeats of random rows when fewer."""
    if len(points) == 0:
        raise UserInputError("no points left to sample (empty crop box or segmentation)")
    if len(points) > n:
        return farthest_point_sample(points, n, seed=seed)
    extra = np.random.default_rng(seed).integers(len(points), size=n - len(points))
    return np.concatenate([points, points[extra]], axis=0)


def _pre_sample(points: np.ndarray, limit: int | None, seed: int) -> np.ndarray:
    """A seeded uniform random subset of at most ``limit`` rows (all rows when ``limit`` is None)."""
    if limit is None or len(points) <= limit:
        return points
    keep = np.random.default_rng(seed).choice(len(points), size=limit, replace=False)
    return points[np.sort(keep)]


def _centred(points: np.ndarray) -> np.ndarray:
    out = np.array(points, dtype=np.float32)
    out[:, :3] -= out[:, :3].mean(axis=0)
    return out


def hitl_d_observation(config: HitlDConfig, cloud_xyzrgb: np.ndarray, ee_position: np.ndarray,
                       seed: int = 0) -> dict:
    """HITL-D observation from a base-frame colour cloud.

    Parameters
    ----------
    config : HitlDConfig
    cloud_xyzrgb : ndarray (M, 6)
        Base frame, m; rgb in 0..1. Rows with non-finite xyz are dropped.
    ee_position : ndarray (3,)
        Base frame, m.
    seed : int
        FPS start point.

    Returns
    -------
    dict
        ``point_cloud`` (n_points, 6) float32 (xyz centred), ``state`` (3,) float32.
    """
    cloud = np.asarray(cloud_xyzrgb, dtype=np.float64)
    cloud = cloud[np.isfinite(cloud[:, :3]).all(axis=1)]
    cropped = _pre_sample(crop_box(cloud, config.crop_min, config.crop_max), config.fps_input_max, seed)
    points = _to_count(cropped, config.n_points, seed)
    return {K.OBS_POINT_CLOUD: _centred(points), K.OBS_STATE: np.asarray(ee_position, dtype=np.float32)}


def hitl_hgd_observation(config: HitlHgdConfig, segmented_xyz: np.ndarray, centroids: dict,
                         seed: int = 0) -> dict:
    """HITL-HGD observation from base-frame segmented points and centroids.

    Parameters
    ----------
    config : HitlHgdConfig
    segmented_xyz : ndarray (M, 3)
        Base frame, the points of the task objects and the gripper only.
    centroids : dict str -> ndarray (3,)
        Base frame; needs the gripper, forearm-marker and every task-object prompt.
    seed : int
        FPS start point.

    Returns
    -------
    dict
        ``point_cloud`` (n_points, 3) float32 (centred), ``state`` (4 K,) float32.
    """
    pts = np.asarray(segmented_xyz, dtype=np.float64)[:, :3]
    pts = _pre_sample(pts[np.isfinite(pts).all(axis=1)], config.fps_input_max, seed)
    if len(pts) > config.n_points:
        pts = hgd_downsample(pts, config.n_points, voxel=config.voxel_size, large=config.voxel_trigger_points,
                             min_voxels=config.voxel_min_voxels, shrink=config.voxel_shrink, seed=seed)
    points = _to_count(pts, config.n_points, seed)
    needed = (config.gripper_prompt, config.forearm_prompt, *config.task_objects)
    missing = [p for p in needed if p not in centroids]
    if missing:
        raise UserInputError(f"no centroid for prompts {missing}")
    state = constraint_vector(centroids[config.gripper_prompt], centroids[config.forearm_prompt],
                              [centroids[o] for o in config.task_objects])
    return {K.OBS_POINT_CLOUD: _centred(points), K.OBS_STATE: state.astype(np.float32)}


def _to_base(xyz: np.ndarray, camera_to_base: np.ndarray) -> np.ndarray:
    return xyz @ camera_to_base[:3, :3].T + camera_to_base[:3, 3]


def step_observation(config: PolicyConfig, step: dict, demos: Demonstrations, seed: int = 0) -> dict:
    """The observation of one stored step (``demos.steps(...)`` arrays at one index).

    Parameters
    ----------
    config : HitlDConfig or HitlHgdConfig
    step : dict
        One step: ``point_cloud`` (N, 6), ``ee_position`` (3,), ``centroids`` (prompt -> (3,)) and,
        for HITL-HGD, ``point_labels`` (N,).
    demos : Demonstrations
        For the camera pose and the label -> prompt map.
    seed : int

    Returns
    -------
    dict
        As :func:`hitl_d_observation` or :func:`hitl_hgd_observation`.
    """
    pose = demos.camera_to_base
    cloud = np.asarray(step[K.POINT_CLOUD])
    if config.method == HITL_D:
        # the random subset (fast presets) is taken from the raw rows, before the transform
        cloud = _pre_sample(cloud, config.fps_input_max, seed).astype(np.float64)
        cloud = np.concatenate([_to_base(cloud[:, :3], pose), cloud[:, 3:]], axis=1)
        return hitl_d_observation(config, cloud, step[K.EE_POSITION], seed)
    if K.POINT_LABELS not in step:
        raise UserInputError("HITL-HGD needs point_labels in the demonstrations", path=demos.path)
    wanted = {config.gripper_prompt, *config.task_objects}
    labels = [lab for lab, prompt in demos.point_label_prompts.items() if prompt in wanted]
    segmented = _pre_sample(cloud[np.isin(step[K.POINT_LABELS], labels), :3], config.fps_input_max, seed)
    centroids = {p: _to_base(np.asarray(c, dtype=np.float64), pose) for p, c in step[K.CENTROIDS].items()}
    return hitl_hgd_observation(config, _to_base(segmented.astype(np.float64), pose), centroids, seed)


def pose_action(config: PolicyConfig, ee_quaternion: np.ndarray) -> np.ndarray:
    """Training label from end-effector quaternions (..., 4): Euler (HITL-D) or 6-D (HITL-HGD)."""
    return matrix_to_action(config.method, quaternion_to_matrix(ee_quaternion)).astype(np.float32)


def resolve_task_objects(config: PolicyConfig, demos: Demonstrations) -> PolicyConfig:
    """HITL-HGD config with ``task_objects`` taken from the demonstrations when it has none."""
    if config.method != HITL_HGD or config.task_objects:
        return config
    if not demos.task_objects:
        raise UserInputError("names no task_objects; set task_objects in the policy config", path=demos.path)
    return dataclasses.replace(config, task_objects=tuple(demos.task_objects))


def build_training_set(config: PolicyConfig, demos: Demonstrations, *, episodes=None, seed: int = 0,
                       show_progress: bool = True) -> dict:
    """Observations and actions of the evenly subsampled steps, ready for training.

    Parameters
    ----------
    config : PolicyConfig
        ``training.subsample_steps`` steps are taken per episode.
    demos : Demonstrations
    episodes : iterable of int, optional
        Episodes to use (default all).
    seed : int
        FPS start points (``seed + step index``).
    show_progress : bool

    Returns
    -------
    dict
        ``point_cloud`` (F, n, C) float32, ``state`` (F, S) float32, ``action`` (F, A) float32 and
        ``index`` (F,) int64 (the global step numbers used); frames with a non-finite state (an
        unseen centroid) are left out.
    """
    indices = subsample_indices(demos.episode_ends, config.training.subsample_steps, episodes)
    points, states, kept = [], [], []
    quats = np.asarray(demos.array(K.EE_QUATERNION)[indices])
    with Progress(disable=not show_progress, transient=True) as progress:
        job = progress.add_task(f"{config.method}: observations", total=len(indices))
        for chunk in np.array_split(indices, max(1, len(indices) // 64)):
            steps = demos.steps(chunk)
            for j, index in enumerate(chunk):
                step = {K.POINT_CLOUD: steps[K.POINT_CLOUD][j], K.EE_POSITION: steps[K.EE_POSITION][j],
                        K.CENTROIDS: {p: c[j] for p, c in steps[K.CENTROIDS].items()}}
                if K.POINT_LABELS in steps:
                    step[K.POINT_LABELS] = steps[K.POINT_LABELS][j]
                obs = step_observation(config, step, demos, seed=seed + int(index))
                if np.isfinite(obs[K.OBS_STATE]).all():
                    points.append(obs[K.OBS_POINT_CLOUD])
                    states.append(obs[K.OBS_STATE])
                    kept.append(int(index))
                progress.advance(job)
    if not kept:
        raise UserInputError("no usable frames (every state had an unseen centroid)", path=demos.path)
    position = {int(i): k for k, i in enumerate(indices)}
    actions = pose_action(config, quats[[position[i] for i in kept]])
    return {K.OBS_POINT_CLOUD: np.stack(points), K.OBS_STATE: np.stack(states),
            K.ACTION: actions, "index": np.asarray(kept, dtype=np.int64)}

