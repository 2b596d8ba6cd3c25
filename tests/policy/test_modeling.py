"""Modeling: the horizon-1 shortcut is exact, the normaliser inverts, prediction is deterministic."""

import math

import numpy as np
import pytest
import torch

from hitl_study.errors import UserInputError
from hitl_study.policy.configuration import UNetConfig
from hitl_study.policy.modeling import DiffusionPolicy, PointEncoder
from hitl_study.policy.normalizer import MinMaxNormalizer
from hitl_study.policy.presets import make_config
from hitl_study.policy.unet import ConditionalUnet1D

from .conftest import tiny_config


def _copy_into_centre_tap(full: ConditionalUnet1D, tapped: ConditionalUnet1D) -> None:
    src = full.state_dict()
    out = {}
    for key, value in tapped.state_dict().items():
        ref = src[key]
        out[key] = ref.permute(2, 0, 1) if ref.dim() == 3 else ref
    tapped.load_state_dict(out)


def test_centre_tap_unet_equals_conv1d_unet():
    torch.manual_seed(0)
    dims = dict(down_dims=(16, 32, 48), n_groups=8, blocks_per_level=2, mid_blocks=2, step_embed_dim=16)
    full = ConditionalUnet1D(6, 20, UNetConfig(**dims, centre_tap=False))
    tapped = ConditionalUnet1D(6, 20, UNetConfig(**dims, centre_tap=True))
    _copy_into_centre_tap(full, tapped)
    full, tapped = full.double(), tapped.double()  # compare the maths, not float32 round-off
    x, t, cond = torch.randn(5, 6).double(), torch.randint(0, 100, (5,)), torch.randn(5, 20).double()
    with torch.no_grad():
        a, b = full(x, t, cond), tapped(x, t, cond)
    assert a.shape == (5, 6)
    torch.testing.assert_close(a, b, rtol=1e-9, atol=1e-10)
    # the precomputed-FiLM inference path gives the same numbers as the training forward
    steps = torch.tensor([90, 40])
    films = tapped.film_shared(steps, cond)
    with torch.no_grad():
        for i, s in enumerate(steps):
            torch.testing.assert_close(tapped.denoise(x, [f[i] for f in films]),
                                       tapped(x, s.repeat(5), cond), rtol=1e-9, atol=1e-10)


def test_unet_uses_the_condition_and_the_step():
    torch.manual_seed(1)
    net = ConditionalUnet1D(3, 8, UNetConfig(down_dims=(16, 32), centre_tap=True))
    x, cond = torch.randn(4, 3), torch.randn(4, 8)
    with torch.no_grad():
        base = net(x, torch.full((4,), 10), cond)
        assert (net(x, torch.full((4,), 80), cond) - base).abs().max() > 1e-4
        assert (net(x, torch.full((4,), 10), cond + 1) - base).abs().max() > 1e-4


def test_point_encoder_is_permutation_invariant():
    torch.manual_seed(2)
    enc = PointEncoder(6, make_config("hitl_d", "thesis").encoder)
    pts = torch.randn(2, 300, 6)
    perm = torch.randperm(300)
    with torch.no_grad():
        torch.testing.assert_close(enc(pts), enc(pts[:, perm]))
    assert enc(pts).shape == (2, 128)


def test_normaliser_min_max_and_constant_channels():
    data = torch.tensor([[0.0, 5.0, 2.0], [10.0, 5.0, 4.0], [5.0, 5.0, 3.0]])
    norm = MinMaxNormalizer(3).fit(data)
    y = norm.normalize(data)
    torch.testing.assert_close(y[:, 0], torch.tensor([-1.0, 1.0, 0.0]))
    torch.testing.assert_close(y[:, 1], torch.zeros(3))  # constant channel -> 0, not blown up
    torch.testing.assert_close(norm.unnormalize(y), data)


def test_circular_normaliser_keeps_angles_near_pi_continuous():
    # roll of a gripper pointing down: around +-pi, i.e. split by the wrap seam
    angles = torch.tensor([[math.pi - 0.1], [-math.pi + 0.1], [math.pi - 0.05], [-math.pi + 0.02]])
    norm = MinMaxNormalizer(1, (True,)).fit(angles)
    y = norm.normalize(angles)
    assert y.min() >= -1 - 1e-6 and y.max() <= 1 + 1e-6
    # a plain min-max would spread them over the full 2 pi; re-centred they span 0.2 rad
    assert float(2 / norm.scale[0]) == pytest.approx(0.2, abs=1e-5)
    back = norm.unnormalize(y)
    np.testing.assert_allclose(torch.cos(back - angles).numpy(), 1.0, atol=1e-6)


def test_predict_is_deterministic_and_returns_a_rotation():
    torch.manual_seed(0)
    config = tiny_config("hitl_hgd", task_objects=("a", "b"))
    policy = DiffusionPolicy(config).eval()
    rng = np.random.default_rng(0)
    obs = {"point_cloud": rng.normal(size=(128, 3)).astype(np.float32), "state": rng.normal(size=8).astype(np.float32)}
    r1, r2 = policy.predict(obs), policy.predict(obs)
    np.testing.assert_array_equal(r1, r2)
    np.testing.assert_allclose(r1 @ r1.T, np.eye(3), atol=1e-6)
    assert np.linalg.det(r1) == pytest.approx(1.0, abs=1e-6)
    other = policy.predict(obs, generator=torch.Generator().manual_seed(123))
    assert np.abs(other - r1).max() > 1e-6  # the noise seed matters to an untrained net
    batch = policy.predict_batch({k: np.stack([v, v]) for k, v in obs.items()})
    np.testing.assert_allclose(batch[0], r1, atol=1e-6)
    with pytest.raises(UserInputError, match="point_cloud must be"):
        policy.predict({"point_cloud": obs["point_cloud"][:50], "state": obs["state"]})
    with pytest.raises(UserInputError, match="state must be"):
        policy.predict({"point_cloud": obs["point_cloud"], "state": obs["state"][:3]})


def test_hgd_without_task_objects_is_refused():
    with pytest.raises(UserInputError, match="task object"):
        DiffusionPolicy(make_config("hitl_hgd"))
