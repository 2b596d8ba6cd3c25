"""The assistance ceiling: ``hitl_oracle`` proposes the plan's orientation for the operator's phase."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hitl_study.control import make_controller
from hitl_study.errors import UserInputError
from hitl_study.sim.scene import TaskScene
from hitl_study.types import DeviceState, Phase


@pytest.fixture(scope="module")
def scene():
    with TaskScene("screwdriver", seed=0) as s:
        yield s


def _angle_deg(a: np.ndarray, b: Rotation) -> float:
    return float(np.degrees((Rotation.from_matrix(a).inv() * b).magnitude()))


def test_it_proposes_the_operators_phase_at_the_nearest_symmetric_yaw(scene):
    state = scene.reset(0)
    target = Rotation.from_euler("z", np.radians(80.0)) * Rotation.from_euler("x", np.pi)
    phase = Phase("grasp", "cube", np.zeros(3), target.as_quat(), "close", 0.006, 10.0,
                  yaw_period=np.pi / 2)
    oracle = make_controller("hitl_oracle")
    oracle.bind_scene(scene, operator_phase=lambda: phase)
    proposal = oracle.source.target(state)
    hand = Rotation.from_quat(state.ee_quaternion)
    # of the four equivalent grasps the one nearest the hand, not the plan's own
    assert _angle_deg(proposal, phase.nearest_target(hand)) < 1e-6
    options = [Rotation.from_euler("z", k * np.pi / 2) * target for k in range(4)]
    assert min((hand.inv() * o).magnitude() for o in options) == pytest.approx(
        (hand.inv() * Rotation.from_matrix(proposal)).magnitude())


def test_a_phase_without_an_orientation_holds_the_last_proposal_and_bias_turns_it(scene):
    state = scene.reset(0)
    first = scene.plan()[0]
    phases = iter([first, Phase("lift", "screwdriver", np.zeros(3), None, None, 0.01, 180.0)])
    current = {"phase": next(phases)}
    oracle = make_controller("hitl_oracle", bias_deg=[0.0, 0.0, 6.0])
    oracle.bind_scene(scene, operator_phase=lambda: current["phase"])
    before = oracle.source.target(state)
    current["phase"] = next(phases)
    assert np.array_equal(oracle.source.target(state), before)  # held
    planned = Rotation.from_quat(first.target_quaternion)
    assert _angle_deg(before, planned) == pytest.approx(6.0, abs=1e-6)
    assert _angle_deg(before, Rotation.from_euler("z", np.radians(6.0)) * planned) < 1e-6


def test_without_an_operator_phase_it_follows_the_plan_by_position(scene):
    """A person cannot say which phase they are on: the oracle moves on once the hand is there."""
    state = scene.reset(0)
    plan = scene.plan()
    oracle = make_controller("hitl_oracle")
    oracle.bind_scene(scene)
    assert _angle_deg(oracle.source.target(state), Rotation.from_quat(plan[0].target_quaternion)) < 1e-6
    assert oracle.source._key == (plan[0].name, plan[0].object)
    at_approach = type(state)(np.asarray(plan[0].target_position), state.ee_quaternion,
                              state.joint_positions, state.joint_velocities, 1.0)
    oracle.source.target(at_approach)
    assert oracle.source._key == (plan[1].name, plan[1].object)


def test_it_never_translates_and_its_source_cannot_be_replaced(scene):
    state = scene.reset(0)
    oracle = make_controller("hitl_oracle")
    oracle.bind_scene(scene, operator_phase=lambda: scene.plan()[0])
    cmd = oracle.step(DeviceState(), state)
    np.testing.assert_array_equal(cmd.linear, np.zeros(3))
    assert np.linalg.norm(cmd.angular) > 0.05  # home is far from pointing down: it turns
    with pytest.raises(UserInputError, match="source"):
        make_controller("hitl_oracle", source="fixed", target_quaternion=[0, 0, 0, 1])


def test_a_simulated_participant_solves_shape_match_with_it_without_a_switch():
    from hitl_study.workflows.validate import run_simulated_trial

    row = run_simulated_trial("shape_match", "hitl_oracle", seed=1, timeout_s=90.0)
    assert row["success"], row
    assert row["switches"] == 0
    assert row["time_s"] < 60.0
