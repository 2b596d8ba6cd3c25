"""Training: one demonstration is reproduced, the loss falls, checkpoints reload and resume exactly."""

import numpy as np
import pytest
import torch

from hitl_study.cli import main
from hitl_study.errors import UserInputError
from hitl_study.policy import keys as K
from hitl_study.policy.checkpoint import load_checkpoint, load_policy, policy_from_checkpoint, save_checkpoint
from hitl_study.policy.dataset import load_demonstrations
from hitl_study.policy.modeling import action_to_matrix
from hitl_study.policy.observations import build_training_set
from hitl_study.policy.presets import save_config_file
from hitl_study.policy.rotations import geodesic_angle_deg, matrix_to_rotation_6d
from hitl_study.policy.training import loss_paths, random_rotations, rotate_sample, train
from hitl_study.perception import alignment_error

from .conftest import tiny_config


def _errors_on_own_frames(policy, demos_path):
    data = build_training_set(policy.config, load_demonstrations(demos_path), show_progress=False)
    pred = policy.predict_batch({K.OBS_POINT_CLOUD: data[K.OBS_POINT_CLOUD], K.OBS_STATE: data[K.OBS_STATE]})
    truth = action_to_matrix(policy.config, data[K.ACTION])
    return geodesic_angle_deg(pred, truth), truth


@pytest.fixture(scope="module")
def trained_d(one_demo, tmp_path_factory):
    out = tmp_path_factory.mktemp("ckpt") / "hitl_d.pt"
    result = train(tiny_config("hitl_d"), one_demo, out, steps=200, seed=0, show_progress=False)
    return result


def test_hitl_d_reproduces_its_demonstration(trained_d, one_demo):
    policy = load_policy(trained_d.checkpoint)
    errors, truth = _errors_on_own_frames(policy, one_demo)
    assert np.median(errors) <= 5.0
    # the demonstration really turns (so a constant guess would fail) ...
    spread = geodesic_angle_deg(truth[0], truth[-1])
    assert spread > 30
    # ... and in base-frame Euler angles it sits on the roll seam at +-180 deg, which the fitted
    # reference rotation moves away: the policy's own roll stays far from +-180
    roll = np.degrees(np.arctan2(truth[:, 2, 1], truth[:, 2, 2]))
    assert np.abs(roll).min() > 165 and np.abs(roll).max() > 179.9
    own = np.degrees(build_training_set(policy.config, load_demonstrations(one_demo), show_progress=False)[K.ACTION])
    assert np.abs(own[:, 0]).max() < 45


def test_loss_decreases_and_curve_is_saved(trained_d):
    csv_path, png_path = loss_paths(trained_d.checkpoint)
    assert csv_path == trained_d.loss_csv and png_path.stat().st_size > 1000
    history = np.loadtxt(csv_path, delimiter=",", skiprows=1)
    assert history.shape == (200, 3) and history[-1, 0] == 200
    first, last = history[:20, 1].mean(), history[-20:, 1].mean()
    assert last < 0.1 * first
    assert history[5, 2] < history[15, 2]  # warm-up: the learning rate rises first


def test_checkpoint_carries_config_normaliser_provenance_and_reloads_identically(trained_d, one_demo, tmp_path):
    data = load_checkpoint(trained_d.checkpoint)
    assert data["config"]["method"] == "hitl_d" and data["config"]["training"]["steps"] == 200
    # the label lead and the fitted Euler reference travel with the checkpoint
    assert data["config"]["label_lead_s"] == 0.0
    assert len(data["config"]["euler_reference"]) == 4
    assert load_policy(trained_d.checkpoint).config.euler_reference == tuple(data["config"]["euler_reference"])
    assert "action_normalizer.scale" in data["model"] and "state_normalizer.offset" in data["model"]
    prov = data["provenance"]
    assert prov["demos_sha256"] == load_demonstrations(one_demo).content_hash()
    assert prov["train_time_s"] > 0 and prov["torch_version"] and prov["seed"] == 0
    policy = policy_from_checkpoint(data)
    copy = save_checkpoint(tmp_path / "copy.pt", {k: v for k, v in data.items() if k not in ("format", "format_version")})
    again = load_policy(copy)
    obs = build_training_set(policy.config, load_demonstrations(one_demo), show_progress=False)
    batch = {K.OBS_POINT_CLOUD: obs[K.OBS_POINT_CLOUD][:8], K.OBS_STATE: obs[K.OBS_STATE][:8]}
    np.testing.assert_array_equal(policy.predict_batch(batch), again.predict_batch(batch))
    # the saved weights are the EMA's, not the last raw ones
    raw = data["training_state"]["model"]
    assert any(not torch.equal(raw[k], data["model"][k]) for k in raw if k.endswith("weight"))


def test_resume_continues_exactly(one_demo, tmp_path):
    config = tiny_config("hitl_d")
    straight = train(config, one_demo, tmp_path / "a.pt", steps=40, seed=1, show_progress=False)
    cut = train(config, one_demo, tmp_path / "b.pt", steps=40, stop_at=20, seed=1, show_progress=False)
    assert cut.steps == 20
    resumed = train(config, one_demo, tmp_path / "b.pt", resume=True, show_progress=False)  # to the planned 40
    assert resumed.start_step == 20 and resumed.steps == 40
    a, b = load_checkpoint(straight.checkpoint), load_checkpoint(resumed.checkpoint)
    for key, value in a["model"].items():
        torch.testing.assert_close(b["model"][key], value, rtol=0, atol=0)
    np.testing.assert_array_equal(np.asarray(a["loss_history"]), np.asarray(b["loss_history"]))
    with pytest.raises(UserInputError, match="already has 40 steps"):
        train(config, one_demo, tmp_path / "b.pt", steps=30, resume=True, show_progress=False)
    with pytest.raises(UserInputError, match="different config"):
        train(tiny_config("hitl_d", training={"lr": 1e-3}), one_demo, tmp_path / "b.pt", steps=50,
              resume=True, show_progress=False)
    with pytest.raises(UserInputError, match="nothing to resume"):
        train(config, one_demo, tmp_path / "c.pt", steps=5, resume=True, show_progress=False)


def test_hitl_hgd_reproduces_its_demonstration(one_demo, tmp_path):
    result = train(tiny_config("hitl_hgd"), one_demo, tmp_path / "hgd.pt", steps=200, seed=0, show_progress=False)
    policy = load_policy(result.checkpoint)
    assert policy.config.task_objects == ("red_box", "blue_box")  # taken from the demonstrations
    errors, _ = _errors_on_own_frames(policy, one_demo)
    assert np.median(errors) <= 5.0


def test_rotation_simulation_is_consistent():
    g = torch.Generator().manual_seed(0)
    q = random_rotations(4, (10.0, 10.0, 90.0), g)
    angles = geodesic_angle_deg(q, torch.eye(3).expand(4, 3, 3))
    assert float(angles.max()) < 100 and float(angles.min()) > 0
    rng = np.random.default_rng(0)
    gripper, forearm = rng.normal(size=3), rng.normal(size=3)
    objects = rng.normal(size=(2, 3))
    diffs = (objects - gripper).ravel()
    errors = [alignment_error(forearm, gripper, o) for o in objects]
    state = torch.tensor(np.concatenate([diffs, errors]), dtype=torch.float32).repeat(4, 1)
    points = torch.randn(4, 10, 3)
    label = torch.as_tensor(random_rotations(4, (180.0, 90.0, 180.0), g))
    p2, s2, a2 = rotate_sample(points, state, matrix_to_rotation_6d(label), q, 2)
    for i in range(4):
        qi = q[i].numpy()
        np.testing.assert_allclose(p2[i].numpy(), points[i].numpy() @ qi.T, atol=1e-5)
        # the rotated state is the constraint vector of the rotated scene
        rot = lambda v: qi @ v  # noqa: E731
        expected = np.concatenate([((objects @ qi.T) - rot(gripper)).ravel(),
                                   [alignment_error(rot(forearm), rot(gripper), rot(o)) for o in objects]])
        np.testing.assert_allclose(s2[i].numpy(), expected, atol=1e-5)
    from hitl_study.policy.rotations import rotation_6d_to_matrix
    np.testing.assert_allclose(rotation_6d_to_matrix(a2).numpy(), (q @ label).numpy(), atol=1e-5)


def test_train_cli(one_demo, tmp_path, capsys):
    config_file = save_config_file(tiny_config("hitl_hgd", rotation_augmentation_deg=(0.0, 0.0, 30.0)),
                                   tmp_path / "tiny.yaml")
    out = tmp_path / "cli.pt"
    assert main(["train", str(config_file), "--demos", str(one_demo), "--out", str(out), "--steps", "6"]) == 0
    assert "steps 0 -> 6" in capsys.readouterr().out
    assert main(["train", str(config_file), "--demos", str(one_demo), "--out", str(out), "--steps", "8",
                 "--resume"]) == 0
    assert load_checkpoint(out)["training_state"]["step"] == 8
    assert main(["train", "hitl_q", "--demos", str(one_demo), "--out", str(out)]) == 2
    assert main(["train", str(config_file), "--demos", str(tmp_path / "none.zarr"), "--out", str(out)]) == 2
    assert "no such demonstration directory" in capsys.readouterr().err


def test_synthetic_demos_cli(tmp_path):
    out = tmp_path / "s.zarr"
    assert main(["synthetic-demos", str(out), "--episodes", "2", "--steps", "5", "--points", "50"]) == 0
    assert load_demonstrations(out).n_steps == 10
    assert main(["synthetic-demos", str(out)]) == 2  # exists
