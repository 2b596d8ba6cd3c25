"""Per-channel min-max normaliser to [-1, 1], with optional circular channels (angles).

Its statistics are buffers of an ``nn.Module``, so they travel in the policy's ``state_dict`` and
thus in every checkpoint.
"""

from __future__ import annotations

import math

import torch
from torch import nn

RANGE_EPS = 1e-4


class MinMaxNormalizer(nn.Module):
    """``y = 2 (x - min) / (max - min) - 1`` per channel; constant channels map to 0.

    Parameters
    ----------
    dim : int
        Number of channels (the last axis).
    circular : sequence of bool, optional
        Channels holding angles in radians. Such a channel is first re-centred on its circular mean
        ``c`` over the fitted data and wrapped, ``x' = wrap(x - c)`` in [-pi, pi), and ``x'`` is then
        min-max scaled. The wrap seam thereby lies opposite the data, so data around +-pi are a
        continuous range. :meth:`unnormalize` returns ``x' + c`` (not re-wrapped).

    Notes
    -----
    A channel whose range is below ``RANGE_EPS`` is mapped with unit scale onto 0, as Diffusion
    Policy's ``SingleFieldLinearNormalizer`` does, so a constant action is not blown up.
    """

    def __init__(self, dim: int, circular: tuple[bool, ...] | None = None) -> None:
        super().__init__()
        circ = torch.zeros(dim, dtype=torch.bool) if circular is None else torch.tensor(circular)
        if circ.shape != (dim,):
            raise ValueError(f"circular must have {dim} entries")
        self.register_buffer("circular", circ)
        self.register_buffer("centre", torch.zeros(dim))
        self.register_buffer("scale", torch.ones(dim))
        self.register_buffer("offset", torch.zeros(dim))
        self.register_buffer("fitted", torch.tensor(False))

    def _recentre(self, x: torch.Tensor) -> torch.Tensor:
        if not bool(self.circular.any()):
            return x
        wrapped = torch.remainder(x - self.centre + math.pi, 2 * math.pi) - math.pi
        return torch.where(self.circular, wrapped, x)

    @torch.no_grad()
    def fit(self, data: torch.Tensor) -> MinMaxNormalizer:
        """Set the statistics from ``data`` of shape (N, dim); returns ``self``."""
        data = data.reshape(-1, data.shape[-1]).float()
        if data.shape[0] == 0 or not torch.isfinite(data).all():
            raise ValueError("cannot fit a normaliser on empty or non-finite data")
        mean_angle = torch.atan2(data.sin().mean(0), data.cos().mean(0))
        self.centre.copy_(torch.where(self.circular, mean_angle, torch.zeros_like(mean_angle)))
        x = self._recentre(data)
        lo, hi = x.min(0).values, x.max(0).values
        span = hi - lo
        flat = span < RANGE_EPS
        scale = torch.where(flat, torch.ones_like(span), 2.0 / span.clamp_min(RANGE_EPS))
        offset = torch.where(flat, -lo, -1.0 - lo * scale)
        self.scale.copy_(scale)
        self.offset.copy_(offset)
        self.fitted.fill_(True)
        return self

    def normalize(self, x: torch.Tensor) -> torch.Tensor:
        """Map raw values to about [-1, 1] (exactly, on the fitted data)."""
        return self._recentre(x) * self.scale + self.offset

    def unnormalize(self, y: torch.Tensor) -> torch.Tensor:
        """Inverse of :meth:`normalize` (circular channels come back re-centred, not wrapped)."""
        x = (y - self.offset) / self.scale
        return torch.where(self.circular, x + self.centre, x)
