"""HITL-D and HITL-HGD: the shared orientation controller with a trained diffusion policy as source.

The user translates (and works the gripper); the policy proposes the absolute orientation from
the scene's camera, and the orientation law of :mod:`hitl_study.control.shared` turns the tool
towards it. The policy never translates: the linear command is the user's axes only.

Timing: by default the policy is queried every ``round(control_hz / policy_hz)`` ticks of
*simulated* time and its last target held in between, so a simulated study is deterministic
and independent of the CPU's speed. ``asynchronous=True`` (real-time use) captures the camera in
the control thread at the same cadence and runs perception + inference in a background thread,
holding the last finished target.

References
----------
docs/policy.md; docs/control.md.
"""

from __future__ import annotations

import dataclasses
import math
import time
from functools import partial
from typing import Any

import numpy as np

from hitl_study.control.scene_observation import (
    FOREARM_PROMPT,
    GRIPPER_PROMPT,
    centroids_from_masks,
    prompt_key,
    prompt_masks,
)
from hitl_study.control.shared import SharedLawConfig, SharedMethod
from hitl_study.control.sources import OrientationSource, SourceType
from hitl_study.errors import UserInputError
from hitl_study.policy.keys import ROBOT_PROMPT
from hitl_study.registry import CONTROLLERS, SOURCES
from hitl_study.settings import setting, settings
from hitl_study.types import CheckpointRequest, RobotState


@settings
class PolicySourceConfig:
    """Settings of a diffusion-policy source (``hitl_d``, ``hitl_hgd``)."""

    checkpoint: str = setting("", "policy checkpoint; empty: <policy_dir>/<method>_<task>.pt")
    policy_dir: str = setting("policies", "folder of the default checkpoints (relative: cwd, then repo)")
    # the thesis system queried its policy at about 3 Hz (docs/policy.md)
    policy_hz: float = setting(3.0, "policy queries per second of simulated time", gt=0.0, le=1000.0)
    threads: int = setting(1, "torch threads for inference (1 is fastest at batch 1)", ge=1, le=256)


@settings
class PolicyMethodConfig(SharedLawConfig, PolicySourceConfig):
    """Settings of ``hitl_d`` and ``hitl_hgd``: HITL-D's law and the policy source's."""


def policy_checkpoint(config: PolicySourceConfig, task: str, *, method: str) -> CheckpointRequest:
    """The checkpoint a policy source of ``method`` names for ``task``: ``config.checkpoint``, else
    ``policy_dir/<method>_<task>.pt`` (found on disk by :mod:`hitl_study.workflows.checkpoints`)."""
    if config.checkpoint:
        return CheckpointRequest(method, config.checkpoint, "checkpoint", task)
    return CheckpointRequest(method, f"{config.policy_dir}/{method}_{task}.pt", "policy_dir", task)


def policy_camera(scene: Any, size: tuple[int, int] | None) -> Any:
    """A camera with the scene camera's view at the policy's resolution (None: use the scene's own).

    The checkpoint's ``camera_size`` is the resolution its demonstrations were recorded at, so the
    policy sees in a session what it was trained on (docs/policy.md, "Observation pipeline").
    """
    from hitl_study.sim.camera import Camera

    config = scene.camera.config
    if size is None or (config.width, config.height) == tuple(size):
        return None
    return Camera(scene.world.client, dataclasses.replace(config, width=int(size[0]), height=int(size[1])))


class ColourCloudView:
    """What HITL-D's policy sees: the colour cloud, the end effector's position and the robot's
    own points (for the self-filter)."""

    def bind(self, config: Any, scene: Any) -> None:
        self.scene = scene
        # the observation keeps nothing below the crop box's floor (hitl_d_observation)
        self.floor_z: float | None = float(config.crop_min[2])

    def capture(self, cloud: Any, raw: dict) -> dict:
        raw["cloud"] = np.concatenate([cloud.xyz, cloud.rgb], axis=1)
        # the self-filter's mask: the simulator's ground truth stands in for the arm's model
        raw["robot_mask"] = self.scene.prompt_mask(cloud, ROBOT_PROMPT)
        return raw

    def observe(self, config: Any, raw: dict) -> dict:
        from hitl_study.policy.observations import hitl_d_observation

        return hitl_d_observation(config, raw["cloud"], raw["ee_position"], raw["robot_mask"])


class SegmentView:
    """What HITL-HGD's policy sees: the points of the gripper and the task objects, and the
    centroids of every prompt (None while one is hidden)."""

    def bind(self, config: Any, scene: Any) -> None:
        by_key = {prompt_key(p): p for p in scene.prompts()}
        wanted = (config.gripper_prompt, config.forearm_prompt, *config.task_objects)
        missing = [k for k in wanted if k not in by_key]
        if missing:
            raise UserInputError(
                f"hitl_hgd checkpoint needs prompts {missing}, which task {scene.task_name!r} lacks")
        self.scene = scene
        # the centroids are of every point of a prompt, cropped or not: nothing may be left out
        self.floor_z = None
        self._segment_prompts = [by_key[k] for k in (config.gripper_prompt, *config.task_objects)]
        self._centroid_prompts = [by_key[k] for k in wanted]

    def capture(self, cloud: Any, raw: dict) -> dict:
        masks = prompt_masks(self.scene, cloud, self._centroid_prompts)
        segment = np.zeros(len(cloud), dtype=bool)
        for prompt in self._segment_prompts:
            segment |= masks[prompt]
        raw["segmented"] = cloud.xyz[segment]
        raw["centroids"] = centroids_from_masks(cloud, masks)
        return raw

    def observe(self, config: Any, raw: dict) -> dict | None:
        from hitl_study.policy.observations import hitl_hgd_observation

        if not all(np.isfinite(c).all() for c in raw["centroids"].values()):
            return None
        return hitl_hgd_observation(config, raw["segmented"], raw["centroids"])


class PolicySource(OrientationSource):
    """Orientation source backed by a :class:`~hitl_study.policy.modeling.DiffusionPolicy`.

    Parameters
    ----------
    config : PolicySourceConfig
    method : str
        The policy method whose checkpoints it takes (``"hitl_d"``).
    view : ColourCloudView or SegmentView
        What the method's policy sees of the scene.

    Notes
    -----
    ``capture(state)`` reads the scene (control thread: one render), ``infer(raw)`` runs perception
    + inference (any thread). ``target(state)`` does both every ``period`` calls and holds the
    last target in between; ``latency_s`` is the wall time of the query that produced the held
    target (capture + perception + inference). The period is ``round(control_hz / policy_hz)``
    ticks of *simulated* time, so a simulated study is deterministic whatever the CPU's speed.
    """

    def __init__(self, config: PolicySourceConfig, method: str, view: Any) -> None:
        self.config, self.method, self.view = config, method, view
        self.policy = None
        self.scene = None
        self.period = 1
        self.query_latencies_s: list[float] = []
        self._camera = None
        self.reset()

    def bind(self, scene: Any, operator_phase: Any = None, checkpoint: Any = None) -> None:
        """Observe ``scene``'s camera with the loaded policy ``checkpoint``.

        ``operator_phase`` is not used: the policy sees only what the camera shows.

        Raises
        ------
        UserInputError
            No policy given, or one of another method.
        """
        import torch

        if checkpoint is None:
            raise UserInputError(f"{self.method} needs its policy for task {scene.task_name!r} "
                                 "(hitl_study.workflows.checkpoints loads it)")
        if checkpoint.config.method != self.method:
            raise UserInputError(f"a {checkpoint.config.method} policy given to {self.method}, "
                                 f"which needs a {self.method} one")
        torch.set_num_threads(self.config.threads)
        self.policy, self.scene = checkpoint, scene
        self.period = max(1, round(scene.world.control_hz / self.config.policy_hz))
        self._camera = policy_camera(scene, checkpoint.config.camera_size) or scene.camera
        self.view.bind(checkpoint.config, scene)
        self.reset()

    def reset(self) -> None:
        self._tick = 0
        self._target: np.ndarray | None = None
        self.latency_s = math.nan

    def capture(self, state: RobotState) -> dict:
        """Raw base-frame observation of the scene now (call in the thread that steps the sim)."""
        start = time.perf_counter()
        floor = self.view.floor_z
        # bodies wholly under the observation's floor are left out of the image: the same
        # observation, at a fraction of the frame's cost (docs/simulation.md, "Observation speed")
        hidden = self.scene.bodies_below(floor) if floor is not None else []
        cloud = self._camera.point_cloud(self._camera.render(hidden), in_base=True)
        raw = {"t0": start, "ee_position": np.asarray(state.ee_position, dtype=float)}
        return self.view.capture(cloud, raw)

    def observe(self, raw: dict) -> dict | None:
        """The policy's observation of a captured frame (None: a HITL-HGD prompt is hidden).

        The same functions build the training set from stored frames
        (:func:`hitl_study.policy.observations.step_observation`), with the same seed.
        """
        return self.view.observe(self.policy.config, raw)

    def infer(self, raw: dict) -> np.ndarray | None:
        """Perception + inference on a captured observation; sets ``latency_s``."""
        obs = self.observe(raw)
        if obs is None:
            self.latency_s = time.perf_counter() - raw["t0"]
            return self._target  # a prompt is hidden: keep the last target
        target = self.policy.predict(obs)
        self.latency_s = time.perf_counter() - raw["t0"]
        self.query_latencies_s.append(self.latency_s)
        return target

    def due(self) -> bool:
        """Whether this tick queries the policy (advances the tick counter; never while unbound)."""
        if self.policy is None:
            return False
        due = self._tick % self.period == 0
        self._tick += 1
        return due

    def target(self, observation: RobotState) -> np.ndarray | None:
        if self.policy is None:
            return None  # not bound to a scene yet: no proposal
        if self.due():
            self._target = self.infer(self.capture(observation))
        return self._target


def _policy_source_type(method: str, view: type) -> SourceType:
    return SourceType(lambda config: PolicySource(config, method, view()), PolicySourceConfig,
                      partial(policy_checkpoint, method=method))


SOURCES.add("hitl_d", _policy_source_type("hitl_d", ColourCloudView))
SOURCES.add("hitl_hgd", _policy_source_type("hitl_hgd", SegmentView))
CONTROLLERS.add("hitl_d", SharedMethod(
    "hitl_d", PolicyMethodConfig,
    "HITL-D: user translation, orientation from a diffusion policy (colour cloud + EE xyz)"))
CONTROLLERS.add("hitl_hgd", SharedMethod(
    "hitl_hgd", PolicyMethodConfig,
    "HITL-HGD: user translation, orientation from a diffusion policy (segments + constraints)"))

__all__ = ["FOREARM_PROMPT", "GRIPPER_PROMPT", "ColourCloudView", "PolicyMethodConfig",
           "PolicySource", "PolicySourceConfig", "SegmentView", "policy_checkpoint"]
