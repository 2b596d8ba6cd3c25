"""Policy configs: presets, validation that names the field, config files, round trips."""

import dataclasses
import json
import pickle

import pytest
import torch

from hitl_study.errors import UserInputError
from hitl_study.policy.configuration import EncoderConfig, HitlDConfig, HitlHgdConfig, UNetConfig
from hitl_study.policy.modeling import DiffusionPolicy
from hitl_study.policy.presets import (
    load_config_file, make_config, preset_names, resolve_config, save_config_file,
)


def test_presets_exist_and_fast_is_default():
    assert preset_names() == ["hitl_d:fast", "hitl_d:thesis", "hitl_hgd:fast", "hitl_hgd:thesis"]
    d = resolve_config("hitl_d")
    assert isinstance(d, HitlDConfig) and d.preset == "fast"
    assert (d.n_points, d.point_channels, d.state_dim, d.action_dim) == (2048, 6, 3, 3)
    h = resolve_config("hitl_hgd:thesis")
    assert isinstance(h, HitlHgdConfig) and h.n_points == 1024 and h.point_channels == 3
    assert h.encoder.hidden_dims == (64, 128, 256) and h.encoder.out_dim == 64
    assert resolve_config("hitl_d:thesis").encoder.hidden_dims == (64, 128, 256, 512)
    for name in preset_names():  # the scheduler is the thesis' in every preset
        sc = resolve_config(name).scheduler
        assert (sc.num_train_timesteps, sc.num_inference_steps, sc.beta_schedule, sc.clip_sample,
                sc.prediction_type) == (100, 10, "squaredcos_cap_v2", True, "sample")


def test_thesis_unet_has_about_255m_parameters():
    config = make_config("hitl_d", "thesis")
    with torch.device("meta"):
        policy = DiffusionPolicy(config)
    n = sum(p.numel() for p in policy.parameters())
    assert 240e6 < n < 260e6
    with torch.device("meta"):
        fast = DiffusionPolicy(make_config("hitl_d", "fast"))
    assert sum(p.numel() for p in fast.parameters()) < 5e6


@pytest.mark.parametrize("build, key", [
    (lambda: UNetConfig(down_dims=(60, 128)), "unet.down_dims"),
    (lambda: UNetConfig(down_dims=(64,), kernel_size=4), "unet.kernel_size"),
    (lambda: EncoderConfig(hidden_dims=(), out_dim=8), "encoder.hidden_dims"),
    (lambda: make_config("hitl_d", crop_min=(0, 0, 2.0)), "crop_min"),
    (lambda: make_config("hitl_hgd", task_objects=("gripper",)), "task_objects"),
    (lambda: make_config("hitl_hgd", rotation_augmentation_deg=(0, 0, 200)), "rotation_augmentation_deg"),
    (lambda: make_config("hitl_d", training={"lr": -1.0}), "training.lr"),
    (lambda: make_config("hitl_d", training={"nope": 1}), "training.nope"),
    (lambda: make_config("hitl_d", n_points="many"), "n_points"),
    (lambda: make_config("hitl_x"), "method"),
    (lambda: make_config("hitl_d", fps_input_max=100), "fps_input_max"),
    (lambda: make_config("hitl_d", unet={"kernel_size": "5"}), "unet.kernel_size"),
    (lambda: make_config("hitl_d", unet={"n_groups": 0}), "unet.n_groups"),
    (lambda: make_config("hitl_d", training={"betas": [0.9]}), "training.betas"),
    (lambda: make_config("hitl_d", training={"steps": True}), "training.steps"),
    (lambda: make_config("hitl_d", scheduler={"num_inference_steps": 101}), "scheduler.num_inference_steps"),
    (lambda: make_config("hitl_d", scheduler={"beta_schedule": "cubic"}), "scheduler.beta_schedule"),
    (lambda: make_config("hitl_d", encoder=3), "encoder"),
    (lambda: make_config("hitl_d", euler_reference=(1.0, 0.0, 0.0, 1.0)), "euler_reference"),
    (lambda: make_config("hitl_d", camera_size=(320, 240, 3)), "camera_size"),
    (lambda: make_config("hitl_hgd", voxel_shrink=1.0), "voxel_shrink"),
    (lambda: make_config("hitl_hgd", task_objects=("",)), "task_objects"),
    (lambda: dataclasses.replace(make_config("hitl_d"), n_points=0), "n_points"),
    (lambda: dataclasses.replace(make_config("hitl_d").training, lr=0.0), "training.lr"),
])
def test_validation_names_the_field(build, key):
    with pytest.raises(UserInputError) as info:
        build()
    assert info.value.key == key
    assert key in info.value.message


def test_configs_replace_pickle_and_take_lists():
    config = make_config("hitl_hgd", task_objects=["cross"], training={"betas": [0.9, 0.99]})
    assert config.task_objects == ("cross",) and config.training.betas == (0.9, 0.99)
    assert pickle.loads(pickle.dumps(config)) == config
    assert dataclasses.replace(config, seed=3).seed == 3
    assert "rotation_augmentation_deg" in {f.name for f in dataclasses.fields(config)}
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.seed = 1
    assert make_config("hitl_d", unet=UNetConfig(down_dims=(64,))).unet.down_dims == (64,)


def test_yaml_file_overrides_a_preset_and_errors_give_the_line(tmp_path):
    good = tmp_path / "p.yaml"
    good.write_text("method: hitl_hgd\npreset: fast\ntask_objects: [cross, box]\n"
                    "training:\n  steps: 42\n  batch_size: 16\n")
    config = resolve_config(good)
    assert config.task_objects == ("cross", "box") and config.training.steps == 42
    assert config.training.batch_size == 16 and config.unet == make_config("hitl_hgd").unet
    bad = tmp_path / "bad.yaml"
    bad.write_text("method: hitl_d\nunet:\n  down_dims: [64, 100]\n")
    with pytest.raises(UserInputError) as info:
        resolve_config(bad)
    assert info.value.line == 3 and info.value.key == "unet.down_dims" and str(bad) in str(info.value)
    assert "not multiples of n_groups=8" in str(info.value)
    nested = tmp_path / "nested.yaml"
    nested.write_text("method: hitl_d\ntraining:\n  steps: 10\n  nope: 1\n")
    with pytest.raises(UserInputError, match="unknown key") as info:
        resolve_config(nested)
    assert (info.value.line, info.value.key) == (4, "training.nope")
    with pytest.raises(UserInputError, match="neither a preset"):
        resolve_config(tmp_path / "missing.yaml")


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_config_file_round_trip(tmp_path, suffix):
    config = make_config("hitl_hgd", "thesis", task_objects=("a", "b"), rotation_augmentation_deg=(5, 5, 30))
    path = save_config_file(config, tmp_path / f"c{suffix}")
    assert load_config_file(path) == config
    if suffix == ".json":
        assert json.loads(path.read_text())["method"] == "hitl_hgd"
