"""1-D conditional UNet with FiLM on every residual block, for horizon-1 action denoising.

DP3's ``ConditionalUnet1D`` (itself from Diffusion Policy), reduced to what a horizon of 1 allows:
down- and up-sampling are skipped (a length-1 time axis cannot be halved), every other piece is kept:
``Conv1d(k) -> GroupNorm -> Mish`` blocks, a FiLM ``scale * x + bias`` from the condition on every
down, mid and up residual block, skip connections, a final conv block and a 1x1 output conv.

With ``centre_tap`` the convolutions run on ``(batch, channels)`` tensors as matrix products with
the kernel's centre tap, which at horizon 1 is exactly what a padded ``Conv1d`` computes (tested);
at batch 1 on a CPU that removes most of the per-step cost, which is operator overhead.

References
----------
Ze et al. (2024), 3D Diffusion Policy. Chi et al. (2023), Diffusion Policy.
Perez et al. (2018), FiLM: visual reasoning with a general conditioning layer.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from hitl_study.policy.configuration import UNetConfig


class CentreTapConv1d(nn.Module):
    """A padded ``Conv1d`` applied to horizon-1 input ``(B, C)``: ``x @ W[centre].T + b``.

    The weight keeps all ``kernel_size`` taps, stored tap-major ``(k, out, in)`` so the centre tap
    is a contiguous matrix; the other taps only ever meet zero padding and receive zero gradient.
    """

    def __init__(self, in_channels: int, out_channels: int, kernel_size: int) -> None:
        super().__init__()
        reference = nn.Conv1d(in_channels, out_channels, kernel_size)  # same initialisation as Conv1d
        self.weight = nn.Parameter(reference.weight.detach().permute(2, 0, 1).contiguous())
        self.bias = nn.Parameter(reference.bias.detach().clone())
        self.centre = kernel_size // 2

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.linear(x, self.weight[self.centre], self.bias)


def make_conv(in_channels: int, out_channels: int, kernel_size: int, centre_tap: bool) -> nn.Module:
    """``Conv1d(padding=k // 2)`` on (B, C, 1), or its exact centre-tap form on (B, C)."""
    if centre_tap:
        return CentreTapConv1d(in_channels, out_channels, kernel_size)
    return nn.Conv1d(in_channels, out_channels, kernel_size, padding=kernel_size // 2)


class Conv1dBlock(nn.Module):
    """Conv1d -> GroupNorm -> Mish."""

    def __init__(self, in_channels: int, out_channels: int, kernel_size: int, n_groups: int,
                 centre_tap: bool) -> None:
        super().__init__()
        self.conv = make_conv(in_channels, out_channels, kernel_size, centre_tap)
        self.norm = nn.GroupNorm(n_groups, out_channels)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.mish(self.norm(self.conv(x)))


class ConditionalResidualBlock1D(nn.Module):
    """Two conv blocks with FiLM between them and a (1x1 conv) residual path.

    The FiLM parameters come from ``Mish -> Linear(cond_dim, 2 * out)`` of the condition; the linear
    layer is ``film`` so a caller can evaluate the FiLM of many blocks and steps in one product.
    """

    def __init__(self, in_channels: int, out_channels: int, cond_dim: int, kernel_size: int,
                 n_groups: int, centre_tap: bool) -> None:
        super().__init__()
        self.out_channels = out_channels
        self.block1 = Conv1dBlock(in_channels, out_channels, kernel_size, n_groups, centre_tap)
        self.block2 = Conv1dBlock(out_channels, out_channels, kernel_size, n_groups, centre_tap)
        self.film = nn.Linear(cond_dim, 2 * out_channels)
        self.residual = (
            make_conv(in_channels, out_channels, 1, centre_tap) if in_channels != out_channels
            else nn.Identity()
        )

    def forward(self, x: torch.Tensor, film: torch.Tensor) -> torch.Tensor:
        """``x``: (B, C_in[, 1]); ``film``: (B, 2 C_out), the output of ``self.film(mish(cond))``."""
        scale, bias = film.chunk(2, dim=-1)
        if x.dim() == 3:
            scale, bias = scale.unsqueeze(-1), bias.unsqueeze(-1)
        out = self.block1(x)
        out = self.block2(torch.addcmul(bias, scale, out))
        return out + self.residual(x)


class SinusoidalStepEmbedding(nn.Module):
    """Sinusoidal embedding of the diffusion step, then ``Linear(d, 4d) -> Mish -> Linear(4d, d)``."""

    def __init__(self, dim: int) -> None:
        super().__init__()
        self.dim = dim
        half = dim // 2
        freqs = torch.exp(-math.log(10000.0) * torch.arange(half, dtype=torch.float32) / (half - 1))
        self.register_buffer("freqs", freqs, persistent=False)
        self.mlp = nn.Sequential(nn.Linear(dim, 4 * dim), nn.Mish(), nn.Linear(4 * dim, dim))

    def forward(self, timesteps: torch.Tensor) -> torch.Tensor:
        args = timesteps.float()[:, None] * self.freqs[None, :]
        return self.mlp(torch.cat((args.sin(), args.cos()), dim=-1))


class ConditionalUnet1D(nn.Module):
    """Horizon-1 conditional UNet.

    Parameters
    ----------
    input_dim : int
        Action channels.
    global_cond_dim : int
        Width of the observation feature; the FiLM condition is ``[step embedding, observation]``.
    config : UNetConfig
    """

    def __init__(self, input_dim: int, global_cond_dim: int, config: UNetConfig) -> None:
        super().__init__()
        self.config = config
        k, g = config.kernel_size, config.n_groups
        cond_dim = config.step_embed_dim + global_cond_dim
        self.step_embedding = SinusoidalStepEmbedding(config.step_embed_dim)
        dims = (input_dim, *config.down_dims)

        def block(cin: int, cout: int) -> ConditionalResidualBlock1D:
            return ConditionalResidualBlock1D(cin, cout, cond_dim, k, g, config.centre_tap)

        self.down = nn.ModuleList()
        for cin, cout in zip(dims[:-1], dims[1:]):
            level = [block(cin, cout)] + [block(cout, cout) for _ in range(config.blocks_per_level - 1)]
            self.down.append(nn.ModuleList(level))
        mid = config.down_dims[-1]
        self.mid = nn.ModuleList([block(mid, mid) for _ in range(config.mid_blocks)])
        self.up = nn.ModuleList()
        for cin, cout in reversed(list(zip(dims[1:-1], dims[2:]))):
            level = [block(2 * cout, cin)] + [block(cin, cin) for _ in range(config.blocks_per_level - 1)]
            self.up.append(nn.ModuleList(level))
        start = config.down_dims[0]
        self.final_block = Conv1dBlock(start, start, k, g, config.centre_tap)
        self.final_conv = make_conv(start, input_dim, 1, config.centre_tap)
        self._blocks = [b for level in self.down for b in level] + list(self.mid) + [
            b for level in self.up for b in level
        ]
        self._film_sizes = [2 * b.out_channels for b in self._blocks]

    def film_shared(self, timesteps: torch.Tensor, global_cond: torch.Tensor) -> list[torch.Tensor]:
        """FiLM for ``S`` timesteps shared by all rows: each of shape (S, B, 2 C)."""
        emb = self.step_embedding(timesteps)
        cond = torch.cat(
            (emb[:, None, :].expand(-1, global_cond.shape[0], -1),
             global_cond[None].expand(emb.shape[0], -1, -1)), dim=-1)
        weight = torch.cat([b.film.weight for b in self._blocks], dim=0)
        bias = torch.cat([b.film.bias for b in self._blocks], dim=0)
        return list(F.linear(F.mish(cond), weight, bias).split(self._film_sizes, dim=-1))

    def denoise(self, sample: torch.Tensor, films: list[torch.Tensor]) -> torch.Tensor:
        """The network proper, given precomputed FiLM parameters.

        Parameters
        ----------
        sample : Tensor, shape (B, A)
        films : list of Tensor, each (B, 2 C)

        Returns
        -------
        Tensor, shape (B, A)
        """
        x = sample if self.config.centre_tap else sample.unsqueeze(-1)
        films_iter = iter(films)
        skips = []
        for level in self.down:
            for block in level:
                x = block(x, next(films_iter))
            skips.append(x)
        for block in self.mid:
            x = block(x, next(films_iter))
        # As DP3: the first up level takes the deepest skip; the shallowest skip goes unused.
        for level in self.up:
            x = torch.cat((x, skips.pop()), dim=1)
            for block in level:
                x = block(x, next(films_iter))
        x = self.final_conv(self.final_block(x))
        return x if self.config.centre_tap else x.squeeze(-1)

    def forward(self, sample: torch.Tensor, timesteps: torch.Tensor, global_cond: torch.Tensor) -> torch.Tensor:
        """Denoise ``sample`` (B, A) at per-row ``timesteps`` (B,) given ``global_cond`` (B, G)."""
        emb = self.step_embedding(timesteps)
        cond = F.mish(torch.cat((emb, global_cond), dim=-1))
        films = [b.film(cond) for b in self._blocks]
        return self.denoise(sample, films)
