"""The DP3-style diffusion policy: point encoder, state MLP, conditional UNet, DDIM sampling.

:class:`DiffusionPolicy` is built from a :class:`~hitl_study.policy.configuration.PolicyConfig`
alone. It holds its normalisers as sub-modules, so ``state_dict()`` is the whole trained policy.

References
----------
Ze, Zhang, Zhang, Hu, Wang, Xu (2024). 3D Diffusion Policy. RSS.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from diffusers import DDIMScheduler
from torch import nn

from hitl_study.errors import UserInputError
from hitl_study.policy import rotations
from hitl_study.policy.configuration import HITL_D, HITL_HGD, EncoderConfig, PolicyConfig
from hitl_study.policy.keys import OBS_POINT_CLOUD, OBS_STATE
from hitl_study.policy.normalizer import MinMaxNormalizer
from hitl_study.policy.unet import ConditionalUnet1D


class PointEncoder(nn.Module):
    """Per-point MLP (Linear -> [LayerNorm] -> ReLU), max-pool over points, Linear [+ LayerNorm].

    Parameters
    ----------
    in_channels : int
        3 (xyz) or 6 (xyz + rgb).
    config : EncoderConfig
    """

    def __init__(self, in_channels: int, config: EncoderConfig) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        dims = (in_channels, *config.hidden_dims)
        for i, (cin, cout) in enumerate(zip(dims[:-1], dims[1:])):
            layers.append(nn.Linear(cin, cout))
            last = i == len(config.hidden_dims) - 1
            if not last or config.activate_last:
                if config.layer_norm:
                    layers.append(nn.LayerNorm(cout))
                layers.append(nn.ReLU())
        self.mlp = nn.Sequential(*layers)
        projection: list[nn.Module] = [nn.Linear(config.hidden_dims[-1], config.out_dim)]
        if config.final_norm:
            projection.append(nn.LayerNorm(config.out_dim))
        self.projection = nn.Sequential(*projection)

    def forward(self, points: torch.Tensor) -> torch.Tensor:
        """``points`` (B, N, C) -> feature (B, out_dim)."""
        return self.projection(self.mlp(points).amax(dim=1))


def state_mlp(state_dim: int, hidden: int) -> nn.Sequential:
    """``state -> hidden -> ReLU -> hidden`` (DP3's state MLP)."""
    return nn.Sequential(nn.Linear(state_dim, hidden), nn.ReLU(), nn.Linear(hidden, hidden))


def make_scheduler(config: PolicyConfig) -> DDIMScheduler:
    """diffusers DDIM scheduler from the config, inference steps already set."""
    sc = config.scheduler
    scheduler = DDIMScheduler(
        num_train_timesteps=sc.num_train_timesteps,
        beta_schedule=sc.beta_schedule,
        clip_sample=sc.clip_sample,
        prediction_type=sc.prediction_type,
        set_alpha_to_one=True,
        steps_offset=0,
    )
    scheduler.set_timesteps(sc.num_inference_steps)
    return scheduler


def reference_matrix(config: PolicyConfig) -> np.ndarray | None:
    """``R_ref`` (3, 3) of a config with an ``euler_reference`` quaternion, else None."""
    quaternion = config.euler_reference if config.euler_action else None
    return None if quaternion is None else rotations.quaternion_to_matrix(np.asarray(quaternion, float))


def action_to_matrix(config: PolicyConfig, action: np.ndarray) -> np.ndarray:
    """Action vectors of ``config``'s method (Euler or 6-D) to base-frame rotation matrices ``(..., 3, 3)``.

    With an ``euler_reference`` the Euler angles are those of ``R_ref^T R``, so ``R = R_ref E(a)``.
    """
    matrix = _ACTION_TO_MATRIX[config.method](np.asarray(action, dtype=np.float64))
    ref = reference_matrix(config)
    return matrix if ref is None else ref @ matrix


def matrix_to_action(config: PolicyConfig, matrix: np.ndarray) -> np.ndarray:
    """Base-frame rotation matrices to ``config``'s action vectors (extrinsic xyz Euler of
    ``R_ref^T R``, or 6-D columns)."""
    matrix = np.asarray(matrix, dtype=np.float64)
    ref = reference_matrix(config)
    return _MATRIX_TO_ACTION[config.method](matrix if ref is None else ref.T @ matrix)


_ACTION_TO_MATRIX = {HITL_D: rotations.euler_to_matrix, HITL_HGD: rotations.rotation_6d_to_matrix}
_MATRIX_TO_ACTION = {HITL_D: rotations.matrix_to_euler, HITL_HGD: rotations.matrix_to_rotation_6d}
# Euler angles are circular; the 6-D entries are bounded reals.
_CIRCULAR = {HITL_D: (True, True, True), HITL_HGD: None}


class DiffusionPolicy(nn.Module):
    """Observation (point cloud + state) -> end-effector orientation, by DDIM denoising.

    Parameters
    ----------
    config : HitlDConfig or HitlHgdConfig

    Notes
    -----
    Horizon 1, one observation step, the observation feature as global condition (DP3's
    ``obs_as_global_cond``). Training: noise the normalised action at a random step, predict the
    clean action (``prediction_type="sample"``), mean squared error. Inference: 10 DDIM steps from
    Gaussian noise; the encoder and the FiLM parameters of all steps are computed once per call.
    """

    def __init__(self, config: PolicyConfig) -> None:
        super().__init__()
        if config.state_dim == 0:
            raise UserInputError("HITL-HGD needs at least one task object prompt", key="task_objects")
        self.config = config
        self.encoder = PointEncoder(config.point_channels, config.encoder)
        self.state_mlp = state_mlp(config.state_dim, config.state_hidden_dim)
        self.unet = ConditionalUnet1D(
            config.action_dim, config.encoder.out_dim + config.state_hidden_dim, config.unet
        )
        self.state_normalizer = MinMaxNormalizer(config.state_dim)
        self.action_normalizer = MinMaxNormalizer(config.action_dim, _CIRCULAR[config.method])
        self.scheduler = make_scheduler(config)

    def global_condition(self, points: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        """Observation feature ``[point feature, state feature]``; ``state`` raw (normalised here)."""
        state_feature = self.state_mlp(self.state_normalizer.normalize(state))
        return torch.cat((self.encoder(points), state_feature), dim=-1)

    def compute_loss(self, points: torch.Tensor, state: torch.Tensor, action: torch.Tensor,
                     generator: torch.Generator | None = None) -> torch.Tensor:
        """Denoising loss of one batch.

        Parameters
        ----------
        points : Tensor (B, N, C); state : Tensor (B, S); action : Tensor (B, A), raw units.
        generator : torch.Generator, optional
            Source of the noise and diffusion steps (seeded training).

        Returns
        -------
        Tensor, scalar
        """
        target = self.action_normalizer.normalize(action)
        # drawn on the CPU generator, then moved: the same seed gives the same run on any device
        noise = torch.randn(target.shape, generator=generator, dtype=target.dtype).to(target.device)
        steps = torch.randint(0, self.config.scheduler.num_train_timesteps, (target.shape[0],),
                              generator=generator).to(target.device)
        noisy = self.scheduler.add_noise(target, noise, steps)
        pred = self.unet(noisy, steps, self.global_condition(points, state))
        kind = self.config.scheduler.prediction_type
        goal = {"sample": target, "epsilon": noise,
                "v_prediction": self.scheduler.get_velocity(target, noise, steps)}[kind]
        return F.mse_loss(pred, goal)

    @torch.inference_mode()
    def sample(self, points: torch.Tensor, state: torch.Tensor,
               generator: torch.Generator | None = None) -> torch.Tensor:
        """Raw action (B, A) for a batch of observations (10-step DDIM, deterministic given noise)."""
        if generator is None:
            generator = torch.Generator().manual_seed(self.config.seed)
        cond = self.global_condition(points, state)
        timesteps = self.scheduler.timesteps
        films = self.unet.film_shared(timesteps, cond)  # each (S, B, 2C)
        x = torch.randn((cond.shape[0], self.config.action_dim), generator=generator)
        for i, t in enumerate(timesteps):
            out = self.unet.denoise(x, [f[i] for f in films])
            x = self.scheduler.step(out, t, x).prev_sample
        return self.action_normalizer.unnormalize(x)

    def predict_batch(self, observation: dict, generator: torch.Generator | None = None) -> np.ndarray:
        """Rotation matrices (B, 3, 3) in the robot base frame for a batch of observations.

        Parameters
        ----------
        observation : dict
            ``point_cloud`` (B, N, C) and ``state`` (B, S) arrays (NumPy or torch), as
            :func:`hitl_study.policy.observations.make_observation` returns them stacked.
        generator : torch.Generator, optional
            Initial noise; default: a generator seeded with ``config.seed`` on every call, so equal
            observations give equal orientations.
        """
        points = torch.as_tensor(np.asarray(observation[OBS_POINT_CLOUD]), dtype=torch.float32)
        state = torch.as_tensor(np.asarray(observation[OBS_STATE]), dtype=torch.float32)
        c = self.config
        if points.dim() != 3 or points.shape[1:] != (c.n_points, c.point_channels):
            raise UserInputError(
                f"point_cloud must be (batch, {c.n_points}, {c.point_channels}), got {tuple(points.shape)}")
        if state.dim() != 2 or state.shape[1] != c.state_dim:
            raise UserInputError(f"state must be (batch, {c.state_dim}), got {tuple(state.shape)}")
        action = self.sample(points, state, generator).numpy()
        return action_to_matrix(c, action)

    def predict(self, observation: dict, generator: torch.Generator | None = None) -> np.ndarray:
        """Rotation matrix (3, 3) for one observation (``point_cloud`` (N, C), ``state`` (S,))."""
        batch = {key: np.asarray(observation[key])[None] for key in (OBS_POINT_CLOUD, OBS_STATE)}
        return self.predict_batch(batch, generator)[0]
