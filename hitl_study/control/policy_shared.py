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
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

import hitl_study
from hitl_study.control.base import param
from hitl_study.control.scene_observation import (
    FOREARM_PROMPT,
    GRIPPER_PROMPT,
    centroids_from_masks,
    prompt_key,
    prompt_masks,
)
from hitl_study.control.shared import OwnSourceConfig, SharedOrientationController
from hitl_study.control.sources import AsyncTargets
from hitl_study.errors import UserInputError
from hitl_study.policy.keys import ROBOT_PROMPT
from hitl_study.registry import CONTROLLERS
from hitl_study.types import RobotState


@dataclass(frozen=True)
class PolicySharedConfig(OwnSourceConfig):
    """Settings of the HITL-D / HITL-HGD controllers (the shared law's, plus the policy's)."""

    checkpoint: str = param("", "policy checkpoint; empty: <policy_dir>/<method>_<task>.pt")
    policy_dir: str = param("policies", "folder of the default checkpoints (relative: cwd, then repo)")
    policy_hz: float = param(10.0, "policy queries per second of simulated time", gt=0.0, le=1000.0)
    threads: int = param(1, "torch threads for inference (1 is fastest at batch 1)", ge=1, le=256)


def resolve_checkpoint(config: PolicySharedConfig, method: str, task: str) -> Path:
    """The checkpoint file a controller uses for ``task``.

    Parameters
    ----------
    config : PolicySharedConfig
    method : str
        ``"hitl_d"`` or ``"hitl_hgd"``.
    task : str

    Returns
    -------
    Path
        ``config.checkpoint``, else ``policy_dir/<method>_<task>.pt``; a relative path is looked up
        in the current directory, then in the repository root.

    Raises
    ------
    UserInputError
        No such file (names the expected path and how to train it).
    """
    path = Path(config.checkpoint) if config.checkpoint else Path(config.policy_dir) / f"{method}_{task}.pt"
    candidates = [path] if path.is_absolute() else [Path.cwd() / path,
                                                    Path(hitl_study.__file__).parents[1] / path]
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise UserInputError(
        f"no {method} policy for task {task!r}: expected {candidates[0]}; "
        f"run `hitl-study train-all --methods {method} --tasks {task}` to train it")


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


class PolicySource:
    """Orientation source backed by a :class:`~hitl_study.policy.modeling.DiffusionPolicy`.

    ``view`` is what the method's policy sees of the scene (:class:`ColourCloudView`,
    :class:`SegmentView`). ``capture(state)`` reads the scene (control thread: one render),
    ``infer(raw)`` runs perception + inference (any thread). ``target(state)`` does both every
    ``period`` calls and holds the last target in between; ``latency_s`` is the wall time of the
    query that produced the held target (capture + perception + inference).
    """

    def __init__(self, view: Any) -> None:
        self.view = view
        self.policy = None
        self.scene = None
        self.period = 1
        self.latency_s: float | None = None
        self.query_latencies_s: list[float] = []
        self._camera = None
        self.reset()

    def bind(self, policy: Any, scene: Any, period: int) -> None:
        self.policy, self.scene, self.period = policy, scene, max(1, int(period))
        self._camera = policy_camera(scene, policy.config.camera_size)
        self.view.bind(policy.config, scene)
        self.reset()

    def reset(self) -> None:
        self._tick = 0
        self._target: np.ndarray | None = None
        self.latency_s = None

    def capture(self, state: RobotState) -> dict:
        """Raw base-frame observation of the scene now (call in the thread that steps the sim)."""
        start = time.perf_counter()
        cloud = self._camera.point_cloud(self._camera.render(), in_base=True) \
            if self._camera is not None else self.scene.point_cloud(in_base=True)
        raw = {"t0": start, "ee_position": np.asarray(state.ee_position, dtype=float)}
        return self.view.capture(cloud, raw)

    def observe(self, raw: dict) -> dict | None:
        """The policy's observation of a captured frame (None: a HITL-HGD prompt is hidden).

        The same functions build the training set from stored frames
        (:func:`hitl_study.policy.observations.step_observation`), with the same seed.
        """
        return self.view.observe(self.policy.config, raw)

    def infer(self, raw: dict) -> np.ndarray:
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
        """Whether this tick queries the policy (advances the tick counter)."""
        due = self._tick % self.period == 0
        self._tick += 1
        return due

    def target(self, observation: RobotState) -> np.ndarray | None:
        if self.policy is None:
            return None  # not bound to a scene yet: no proposal
        if self.due():
            self._target = self.infer(self.capture(observation))
        return self._target


class _Inference:
    """The background half of an asynchronous :class:`PolicySource`: ``target(raw) = infer(raw)``."""

    def __init__(self, source: PolicySource) -> None:
        self.source = source

    def target(self, raw: dict) -> np.ndarray | None:
        return self.source.infer(raw)

    @property
    def latency_s(self) -> float | None:
        return self.source.latency_s


class PolicySharedController(SharedOrientationController):
    """Shared orientation control with a diffusion policy bound to the scene (base of both methods).

    Parameters
    ----------
    config : PolicySharedConfig, optional

    Notes
    -----
    Build it with :func:`~hitl_study.control.base.make_controller`, then call
    :meth:`bind_scene` (the sim apparatus does) to load the checkpoint for the scene's task.
    ``latencies_s`` (per tick) is the latency of the target in use; ``source.query_latencies_s``
    lists every query's.
    """

    config_class = PolicySharedConfig
    method: ClassVar[str] = ""  # the checkpoints' method (their file names and config.method)
    view: ClassVar[type] = ColourCloudView  # what the method's policy sees of the scene

    @classmethod
    def check_resources(cls, config: PolicySharedConfig, tasks: Any) -> None:
        """Resolve and load the checkpoint of every task, as :meth:`bind_scene` will: present, a
        checkpoint of a format this code reads, weights that fit its config, this method's policy."""
        from hitl_study.policy.checkpoint import load_policy

        key = "checkpoint" if config.checkpoint else "policy_dir"
        for task in dict.fromkeys(tasks):
            try:
                path = resolve_checkpoint(config, cls.method, task)
                method = load_policy(path).config.method
            except UserInputError as exc:
                raise UserInputError(exc.one_line(), key=key) from None
            if method != cls.method:
                raise UserInputError(f"{path}: a {method} policy; controller {cls.method} needs a "
                                     f"{cls.method} one", key=key)

    def __init__(self, config: PolicySharedConfig | None = None) -> None:
        self.policy_source = PolicySource(self.view())
        super().__init__(config if config is not None else PolicySharedConfig(), source=self.policy_source)

    @classmethod
    def checkpoint_for(cls, config: PolicySharedConfig, task: str) -> Path:
        """The checkpoint :meth:`bind_scene` loads for ``task`` (see :func:`resolve_checkpoint`)."""
        return resolve_checkpoint(config, cls.method, task)

    def bind_scene(self, scene: Any, operator_phase: Any = None) -> None:
        """Load the checkpoint for ``scene``'s task and observe ``scene``'s camera.

        ``operator_phase`` is not used: the policy sees only what the camera shows.

        Raises
        ------
        UserInputError
            Missing checkpoint (names the expected file), or a checkpoint of the other method.
        """
        import torch

        from hitl_study.policy.checkpoint import load_policy

        path = self.checkpoint_for(self.config, scene.task_name)
        policy = load_policy(path)
        if policy.config.method != self.method:
            raise UserInputError(
                f"checkpoint {path} is a {policy.config.method} policy; controller {self.method} "
                f"needs a {self.method} one")
        torch.set_num_threads(self.config.threads)
        self.checkpoint_path = path
        period = round(scene.world.control_hz / self.config.policy_hz)
        self.policy_source.bind(policy, scene, period)
        self.reset()

    def _target(self, state: RobotState) -> tuple[np.ndarray | None, float]:
        src = self.policy_source
        if not self.config.asynchronous or src.policy is None:
            target = src.target(state)
            return target, math.nan if src.latency_s is None else float(src.latency_s)
        if self._worker is None:
            self._worker = AsyncTargets(_Inference(src))
        target, latency = self._worker.latest()
        if src.due():
            self._worker.submit(src.capture(state))
        return target, latency


@CONTROLLERS.register("hitl_d")
class HitlDController(PolicySharedController):
    """HITL-D: user translation; orientation from the colour-cloud diffusion policy (one mode)."""

    method = "hitl_d"
    description = "HITL-D: user translation, orientation from a diffusion policy (colour cloud + EE xyz)"


@CONTROLLERS.register("hitl_hgd")
class HitlHgdController(PolicySharedController):
    """HITL-HGD: user translation; orientation from the segmented-cloud + constraint-vector policy."""

    method = "hitl_hgd"
    view = SegmentView
    description = "HITL-HGD: user translation, orientation from a diffusion policy (segments + constraints)"


__all__ = ["GRIPPER_PROMPT", "FOREARM_PROMPT", "ColourCloudView", "HitlDController",
           "HitlHgdController", "PolicySharedConfig", "PolicySharedController", "PolicySource",
           "SegmentView", "resolve_checkpoint"]
