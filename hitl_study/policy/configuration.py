"""Configuration of the two DP3-style policies: HITL-D and HITL-HGD, each with presets.

A policy is its config plus the modules built from it (:mod:`hitl_study.policy.modeling`); the config
is the model's only constructor argument and travels inside every checkpoint. Two presets per method:

``thesis``
    The sizes of the thesis (docs/policy.md): UNet down dims 512/1024/2048 with two residual
    blocks per level (~255 M parameters), the full encoders, batch 256.
``fast`` (the default)
    Same architecture and point counts, narrower: a UNet small enough that 10 DDIM steps plus the
    encoder take a few milliseconds on a 2-core CPU, so perception + inference fit a 30 Hz loop.

Every dataclass validates itself in ``__post_init__``; errors are
:class:`~hitl_study.errors.UserInputError` naming the field (``unet.down_dims``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import ClassVar

from hitl_study.errors import UserInputError

HITL_D = "hitl_d"
HITL_HGD = "hitl_hgd"
PRESETS = ("thesis", "fast")
DEFAULT_PRESET = "fast"


def _positive(value, name: str) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value <= 0:
        raise UserInputError(f"must be a positive number (got {value!r})", key=name)


def _dims(value, name: str, *, allow_empty: bool = False) -> None:
    if not isinstance(value, tuple) or (not value and not allow_empty):
        raise UserInputError(f"must be a non-empty list of positive integers (got {value!r})", key=name)
    for v in value:
        if isinstance(v, bool) or not isinstance(v, int) or v <= 0:
            raise UserInputError(f"must hold positive integers (got {value!r})", key=name)


@dataclass(frozen=True, kw_only=True)
class EncoderConfig:
    """Per-point MLP, max-pool over points, linear projection (DP3's PointNet encoder).

    Attributes
    ----------
    hidden_dims : tuple of int
        Widths of the per-point MLP.
    out_dim : int
        Width of the projected point feature.
    layer_norm : bool
        LayerNorm after each hidden Linear (DP3's ``use_layernorm``).
    activate_last : bool
        ReLU after the last hidden layer too (DP3's xyz encoder does; its colour encoder does not).
    final_norm : bool
        LayerNorm after the projection.
    """

    hidden_dims: tuple[int, ...]
    out_dim: int
    layer_norm: bool = True
    activate_last: bool = True
    final_norm: bool = True

    def __post_init__(self) -> None:
        _dims(self.hidden_dims, "encoder.hidden_dims")
        _dims((self.out_dim,), "encoder.out_dim")


@dataclass(frozen=True, kw_only=True)
class UNetConfig:
    """1-D conditional UNet with FiLM on every residual block (DP3's ``ConditionalUnet1D``).

    Attributes
    ----------
    down_dims : tuple of int
        Channel widths per level; each must be a multiple of ``n_groups``.
    kernel_size : int
        Conv1d kernel (odd).
    n_groups : int
        GroupNorm groups.
    blocks_per_level : int
        Residual blocks per down level (DP3: 2; SimpleDP3: 1); up levels use the same count.
    mid_blocks : int
        Residual blocks at the bottom.
    step_embed_dim : int
        Sinusoidal diffusion-step embedding width (its MLP is ``dim -> 4 dim -> Mish -> dim``).
    centre_tap : bool
        Run each Conv1d as a matrix product with its centre tap. At horizon 1 with ``padding =
        kernel_size // 2`` the other taps only ever see zero padding, so the result is identical;
        the parameters (all taps) are kept, so checkpoints are interchangeable.
    """

    down_dims: tuple[int, ...]
    kernel_size: int = 5
    n_groups: int = 8
    blocks_per_level: int = 2
    mid_blocks: int = 2
    step_embed_dim: int = 128
    centre_tap: bool = False

    def __post_init__(self) -> None:
        _dims(self.down_dims, "unet.down_dims")
        if self.kernel_size % 2 != 1 or self.kernel_size < 1:
            raise UserInputError(f"must be an odd positive integer (got {self.kernel_size!r})",
                                 key="unet.kernel_size")
        _dims((self.n_groups, self.blocks_per_level, self.mid_blocks, self.step_embed_dim), "unet")
        if self.step_embed_dim % 2:
            raise UserInputError("must be even", key="unet.step_embed_dim")
        bad = [d for d in self.down_dims if d % self.n_groups]
        if bad:
            raise UserInputError(f"widths {bad} are not multiples of n_groups={self.n_groups}",
                                 key="unet.down_dims")


@dataclass(frozen=True, kw_only=True)
class SchedulerConfig:
    """diffusers ``DDIMScheduler`` settings (docs/policy.md)."""

    num_train_timesteps: int = 100
    num_inference_steps: int = 10
    beta_schedule: str = "squaredcos_cap_v2"
    clip_sample: bool = True
    prediction_type: str = "sample"

    def __post_init__(self) -> None:
        _dims((self.num_train_timesteps,), "scheduler.num_train_timesteps")
        _dims((self.num_inference_steps,), "scheduler.num_inference_steps")
        if self.num_inference_steps > self.num_train_timesteps:
            raise UserInputError("must not exceed num_train_timesteps", key="scheduler.num_inference_steps")
        if self.beta_schedule not in ("linear", "scaled_linear", "squaredcos_cap_v2"):
            raise UserInputError(f"unknown schedule {self.beta_schedule!r}", key="scheduler.beta_schedule")
        if self.prediction_type not in ("sample", "epsilon", "v_prediction"):
            raise UserInputError(f"unknown prediction type {self.prediction_type!r}",
                                 key="scheduler.prediction_type")


@dataclass(frozen=True, kw_only=True)
class TrainingConfig:
    """Optimiser, schedule, EMA and data settings (docs/policy.md).

    Attributes
    ----------
    steps : int
        Default number of optimiser steps (``hitl-study train --steps`` overrides).
    batch_size : int
    lr, betas, weight_decay : AdamW settings.
    warmup_steps : int
        Linear warm-up of the cosine schedule (diffusers ``get_cosine_schedule_with_warmup``).
    ema_power, ema_max_decay : float
        EMA decay ``min(max_decay, 1 - (1 + step) ** -power)``; the EMA weights are used to predict.
    subsample_steps : int
        Frames kept per demonstration episode (evenly spaced), as the thesis.
    checkpoint_every : int
        Optimiser steps between checkpoints written during training.
    """

    steps: int = 3000
    batch_size: int = 256
    lr: float = 1e-4
    betas: tuple[float, float] = (0.95, 0.999)
    weight_decay: float = 1e-6
    warmup_steps: int = 500
    ema_power: float = 0.75
    ema_max_decay: float = 0.9999
    subsample_steps: int = 256
    checkpoint_every: int = 500

    def __post_init__(self) -> None:
        for name in ("steps", "batch_size", "subsample_steps", "checkpoint_every"):
            _dims((getattr(self, name),), f"training.{name}")
        _positive(self.lr, "training.lr")
        if not isinstance(self.warmup_steps, int) or self.warmup_steps < 0:
            raise UserInputError("must be a non-negative integer", key="training.warmup_steps")
        if self.weight_decay < 0:
            raise UserInputError("must be >= 0", key="training.weight_decay")
        if len(self.betas) != 2 or not all(0 <= b < 1 for b in self.betas):
            raise UserInputError(f"must be two numbers in [0, 1) (got {self.betas!r})", key="training.betas")
        if not 0 < self.ema_max_decay < 1:
            raise UserInputError("must be in (0, 1)", key="training.ema_max_decay")
        _positive(self.ema_power, "training.ema_power")


@dataclass(frozen=True, kw_only=True)
class PolicyConfig:
    """What both methods share; use :class:`HitlDConfig` or :class:`HitlHgdConfig`.

    Attributes
    ----------
    preset : str
        The preset this config started from (a label; the fields are what counts).
    n_points : int
        Points per observation cloud after down-sampling.
    encoder, unet, scheduler, training : sub-configs.
    state_hidden_dim : int
        State MLP ``state -> h -> ReLU -> h``.
    seed : int
        Seed of the initial DDIM noise at inference (and the default training seed).
    fps_input_max : int or None
        Before down-sampling, keep a seeded uniform random subset of at most this many points
        (None: all points, as the thesis). Farthest point sampling costs ~25 ms for 50k -> 2048
        points here but ~4 ms from 8192; the fast presets use it to fit a 30 Hz loop. The subset
        and the FPS start point are drawn with ``seed`` on every frame, in training and at run
        time alike, after the crop (docs/policy.md, "Observation pipeline").
    label_lead_s : float
        The training label is the end-effector orientation this many seconds after the
        observation (slerp between stored frames, held at the episode's last frame). With 0 the
        label is the orientation the arm already shows, and a policy can learn to copy it, which
        leaves the shared control law nothing to do (docs/policy.md, "Label lead").
    camera_size : (int, int) or None
        Width and height of the camera the policy observes (the study camera's view at this
        resolution; 320x240 by default, where every stage-1 task object shows >= 100 points);
        None: the scene's own camera. The demonstrations must be recorded at the same size
        (checked when training).
    """

    method: ClassVar[str] = ""
    point_channels: ClassVar[int] = 3
    action_dim: ClassVar[int] = 0
    euler_action: ClassVar[bool] = False  # the action is Euler angles (with a reference rotation)
    # observes prompt-segmented objects (their points and centroids), so it needs task_objects
    segments_by_prompt: ClassVar[bool] = False

    preset: str = DEFAULT_PRESET
    n_points: int = 1024
    encoder: EncoderConfig
    state_hidden_dim: int = 64
    unet: UNetConfig
    scheduler: SchedulerConfig = field(default_factory=SchedulerConfig)
    training: TrainingConfig = field(default_factory=TrainingConfig)
    seed: int = 0
    fps_input_max: int | None = None
    label_lead_s: float = 0.75
    camera_size: tuple[int, int] | None = (320, 240)

    def __post_init__(self) -> None:
        _dims((self.n_points,), "n_points")
        if isinstance(self.label_lead_s, bool) or not isinstance(self.label_lead_s, (int, float)) \
                or not 0 <= self.label_lead_s <= 10:
            raise UserInputError(f"must be a number of seconds in [0, 10] (got {self.label_lead_s!r})",
                                 key="label_lead_s")
        if self.camera_size is not None:
            if not isinstance(self.camera_size, tuple) or len(self.camera_size) != 2:
                raise UserInputError(f"must be [width, height] (got {self.camera_size!r})", key="camera_size")
            _dims(self.camera_size, "camera_size")
        if self.fps_input_max is not None:
            _dims((self.fps_input_max,), "fps_input_max")
            if self.fps_input_max < self.n_points:
                raise UserInputError(f"must be >= n_points ({self.n_points})", key="fps_input_max")
        _dims((self.state_hidden_dim,), "state_hidden_dim")
        if not isinstance(self.seed, int) or isinstance(self.seed, bool):
            raise UserInputError(f"must be an integer (got {self.seed!r})", key="seed")

    @property
    def augments_rotation(self) -> bool:
        """Training rotates observations and labels at random (rotation simulation)."""
        return False

    def to_dict(self) -> dict:
        """Plain, JSON-able dict including ``method`` (what checkpoints store)."""
        return {"method": self.method, **dataclasses.asdict(self)}


def _box(value, name: str) -> None:
    if not isinstance(value, tuple) or len(value) != 3:
        raise UserInputError(f"must be three numbers x, y, z (got {value!r})", key=name)


@dataclass(frozen=True, kw_only=True)
class HitlDConfig(PolicyConfig):
    """HITL-D: cropped colour cloud + end-effector xyz -> absolute orientation as Euler angles.

    Attributes
    ----------
    crop_min, crop_max : tuple of 3 floats
        Crop box in the robot base frame, metres (our reading: the thesis cropped a box around the
        workspace; the frame is ours). The default box starts 5 mm above the table top (z = 0), so
        the table plane, ~85 % of the camera's points, is cut away and FPS spends its points on
        the workspace.
    self_filter : bool
        Drop the robot's own points (every link, gripper included) before cropping, as a robot
        self-filter does from the arm's model and joint states; here the simulator's ground-truth
        robot mask (run time) or the stored ``robot`` / ``gripper`` / ``forearm_marker`` labels
        (training). The arm's points show the current orientation, which the policy would
        otherwise learn to copy (docs/policy.md, "Observation pipeline").
    euler_reference : tuple of 4 floats or None
        Quaternion (x, y, z, w) of the reference rotation ``R_ref``: the action is the extrinsic xyz
        Euler angles of ``R_ref^T R``. None: :func:`hitl_study.policy.training.train` fits it (the
        chordal mean of the training labels) and the checkpoint stores the fitted value, so the
        targets sit far from the pitch = +-90 deg gimbal lock (docs/policy.md, "Euler seam").

    Notes
    -----
    Action = extrinsic ``xyz`` Euler angles (:mod:`hitl_study.policy.rotations`). Angle wrap is
    handled by the normaliser: each angle is first re-centred on its circular mean over the training
    set, then wrapped to (-pi, pi], so the +-pi seam lies opposite the data and a gripper pointing
    straight down (roll near +-pi) is a continuous target.
    """

    method: ClassVar[str] = HITL_D
    point_channels: ClassVar[int] = 6
    action_dim: ClassVar[int] = 3
    euler_action: ClassVar[bool] = True

    n_points: int = 2048
    crop_min: tuple[float, float, float] = (0.1, -0.7, 0.005)
    crop_max: tuple[float, float, float] = (1.1, 0.7, 0.8)
    self_filter: bool = True
    euler_reference: tuple[float, float, float, float] | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.euler_reference is not None:
            q = self.euler_reference
            if not isinstance(q, tuple) or len(q) != 4 or not 0.99 < sum(v * v for v in q) < 1.01:
                raise UserInputError(f"must be a unit quaternion [x, y, z, w] (got {q!r})",
                                     key="euler_reference")
        _box(self.crop_min, "crop_min")
        _box(self.crop_max, "crop_max")
        if any(lo >= hi for lo, hi in zip(self.crop_min, self.crop_max)):
            raise UserInputError("must be below crop_max on every axis", key="crop_min")

    @property
    def state_dim(self) -> int:
        return 3


@dataclass(frozen=True, kw_only=True)
class HitlHgdConfig(PolicyConfig):
    """HITL-HGD: segmented xyz cloud + constraint vector -> 6-D rotation (columns).

    Attributes
    ----------
    task_objects : tuple of str
        Segmentation prompts of the task objects, in state order. Empty = take the demonstrations'
        ``task_objects`` attribute when training (the checkpoint then holds the filled-in list).
    gripper_prompt, forearm_prompt : str
        Prompts of the gripper and of the forearm marker (alignment error, thesis Eq. 4.1).
    voxel_size, voxel_shrink, voxel_min_voxels, voxel_trigger_points
        Voxel grid before FPS: applied when a cloud has more than ``voxel_trigger_points`` points;
        cell ``voxel_size`` metres, shrunk by ``voxel_shrink`` until at least ``voxel_min_voxels``
        cells are occupied.
    rotation_augmentation_deg : tuple of 3 floats
        Rotation simulation: uniform random extrinsic ``xyz`` angles within +- these bounds (degrees)
        applied during training to the centred cloud, the centroid differences and the label alike.
        All zero = off.
    """

    method: ClassVar[str] = HITL_HGD
    point_channels: ClassVar[int] = 3
    action_dim: ClassVar[int] = 6
    segments_by_prompt: ClassVar[bool] = True

    n_points: int = 1024
    task_objects: tuple[str, ...] = ()
    gripper_prompt: str = "gripper"
    forearm_prompt: str = "forearm_marker"
    voxel_size: float = 0.005
    voxel_shrink: float = 0.9
    voxel_min_voxels: int = 15000
    voxel_trigger_points: int = 20000
    rotation_augmentation_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        super().__post_init__()
        if not isinstance(self.task_objects, tuple) or not all(
            isinstance(p, str) and p for p in self.task_objects
        ):
            raise UserInputError(f"must be a list of prompt names (got {self.task_objects!r})",
                                 key="task_objects")
        clash = {self.gripper_prompt, self.forearm_prompt} & set(self.task_objects)
        if clash:
            raise UserInputError(f"{sorted(clash)} is the gripper or forearm prompt", key="task_objects")
        _positive(self.voxel_size, "voxel_size")
        if not 0 < self.voxel_shrink < 1:
            raise UserInputError("must be in (0, 1)", key="voxel_shrink")
        _dims((self.voxel_min_voxels, self.voxel_trigger_points), "voxel_min_voxels")
        _box(self.rotation_augmentation_deg, "rotation_augmentation_deg")
        if any(not 0 <= a <= 180 for a in self.rotation_augmentation_deg):
            raise UserInputError("must be in [0, 180] degrees", key="rotation_augmentation_deg")

    @property
    def state_dim(self) -> int:
        return 4 * len(self.task_objects)

    @property
    def augments_rotation(self) -> bool:
        return any(a > 0 for a in self.rotation_augmentation_deg)


CONFIG_CLASSES: dict[str, type[PolicyConfig]] = {HITL_D: HitlDConfig, HITL_HGD: HitlHgdConfig}
