"""Stage-2 tasks of part B: ``recycle`` and the ``pick_place`` object variants.

Every success rule gets a scripted motion that succeeds (tests/sim/follow.py follows the plan) and
one that fails (the object let go beside its goal), headless, each a few simulated seconds.
"""

import json

import numpy as np
import pytest

from follow import phase_command, run_plan
from hitl_study.cli import main
from hitl_study.errors import UserInputError
from hitl_study.registry import TASKS
from hitl_study.sim import quaternions as Q
from hitl_study.sim.scene import TaskScene
from hitl_study.sim.tasks import pick_place as pp
from hitl_study.sim.tasks import recycle as rc
from hitl_study.sim.tasks.base import REACH_MAX_M, REACH_MIN_M
from hitl_study.types import TwistCommand

# (task, task_params) of every new task and variant
CASES = [("recycle", {})] + [("pick_place", {"objects": name}) for name in pp.OBJECTS_NAMES]
IDS = ["recycle"] + list(pp.OBJECTS_NAMES)


@pytest.fixture(scope="module", params=CASES, ids=IDS)
def scene(request):
    task, params = request.param
    s = TaskScene(task, seed=1, task_params=params)
    yield s
    s.close()


def _follow(scene, phases, max_ticks: int = 900) -> None:
    for phase in phases:
        for _ in range(max_ticks):
            cmd, done = phase_command(scene, phase)
            if done:
                break
            scene.step(cmd)


def test_the_new_tasks_are_registered_and_listed(capsys):
    assert {"recycle", "pick_place"} <= set(TASKS.names())
    assert main(["tasks"]) == 0
    out = capsys.readouterr().out
    assert "recycle" in out and "pick_place" in out
    assert "ball_mug" in out  # the variants are named in the one-line summary


def test_the_variants_are_the_literal_of_the_objects_parameter():
    assert set(pp.VARIANTS) == set(pp.OBJECTS_NAMES)
    assert pp.OBJECTS_NAMES == ("ball_mug", "apple_basket", "tape_box", "screwdriver_cylinder")


def test_following_the_plan_succeeds(scene):
    scene.reset(1)
    assert scene.status().success is False
    assert run_plan(scene, max_s=90.0)
    assert scene.status().required_reset is None
    assert scene.plan() == []


def test_letting_go_beside_the_goal_fails_and_requires_a_reset(scene):
    scene.reset(1)
    plan = scene.plan()
    lift = next(i for i, ph in enumerate(plan) if ph.name == "lift")
    obj = plan[0].object
    _follow(scene, plan[:lift + 1])  # approach, grasp and lift the first object
    assert scene.robot_state().grasped_object == obj
    for _ in range(90):  # open where it was lifted, over the table
        scene.step(TwistCommand(gripper=1.0))
    status = scene.status()
    assert status.success is False
    assert status.required_reset == "dropped_outside_target"
    assert not scene.task.in_target(obj)


@pytest.mark.parametrize("region", ["id", "ood"])
def test_layouts_stay_in_their_region_and_in_reach(scene, region):
    regions = scene.task.regions
    inner = regions["id"]
    anchors = []
    for seed in range(6):
        scene.region = region
        scene.reset(seed)
        layout = scene.layout()
        for name in scene.task.anchors:
            xy = np.array(layout[name]["position"][:2])
            assert regions[region].contains(xy), (region, seed, name)
            assert REACH_MIN_M <= np.hypot(*xy) <= REACH_MAX_M
            if region == "ood":  # outside the in-distribution bounds
                assert not inner.contains(xy), (seed, name)
        anchors.append(np.concatenate([layout[n]["position"] for n in scene.task.anchors]))
        assert scene.status().required_reset is None
    assert len(np.unique(np.round(anchors, 4), axis=0)) == 6
    scene.region = "id"


def test_recycle_cans_lie_at_different_angles_and_the_box_is_beside_every_region():
    with TaskScene("recycle", seed=0) as scene:
        for seed in range(5):
            scene.reset(seed)
            headings = []
            for can in rc.CANS:
                quat = np.array(scene.layout()[can]["quaternion"])
                direction = Q.apply(quat, (0.0, 0.0, 1.0))
                assert abs(direction[2]) < 1e-6  # lying: the axis horizontal
                headings.append(np.arctan2(direction[1], direction[0]) % np.pi)
            gaps = [abs((a - b + np.pi / 2) % np.pi - np.pi / 2) for i, a in enumerate(headings)
                    for b in headings[:i]]
            assert min(gaps) == pytest.approx(np.pi / 3, abs=1e-6)
    # the box's wall nearest the cans (y = -0.36 + 0.11 + 0.01) and the farthest a can reaches
    # from the outer region's edge (y = -0.16 less half a can's length)
    box_edge = rc.BOX_XY[1] + rc.BOX_INNER_Y / 2 + rc.BOX_WALL
    assert rc.REGIONS["ood"].lo[1] - rc.CAN_LENGTH / 2 > box_edge + 0.015


def test_recycle_is_not_done_with_two_cans_in_the_box():
    with TaskScene("recycle", seed=2) as scene:
        box = scene.world.object_pose("box")[0]
        for can, x in zip(rc.CANS[:2], rc.SLOT_X):
            scene.world.set_object_pose(can, [box[0] + x, box[1], rc.BOX_WALL + rc.CAN_REST_Z + 0.002],
                                        rc.lying_quaternion(np.pi / 2))
        scene.world.settle(0.5)
        assert scene.task.in_target(rc.CANS[0]) and scene.task.in_target(rc.CANS[1])
        assert scene.status().success is False
        scene.world.set_object_pose(rc.CANS[2], [box[0] + rc.SLOT_X[2], box[1],
                                                 rc.BOX_WALL + rc.CAN_REST_Z + 0.002],
                                    rc.lying_quaternion(np.pi / 2))
        scene.world.settle(0.5)
        assert scene.status().success is True


def test_every_variant_names_its_objects_by_role():
    for name in pp.OBJECTS_NAMES:
        with TaskScene("pick_place", task_params={"objects": name}) as scene:
            assert scene.task.object_names() == ["object", "container"]
            prompts = scene.task.segmentation_prompts()
            assert {"object", "container", "gripper", "forearm marker"} <= set(prompts)
            assert "object_x" in scene.state_columns() and "container_qw" in scene.state_columns()


def test_a_bad_variant_is_one_line_naming_the_key_and_the_allowed_values():
    with pytest.raises(UserInputError) as err:
        TaskScene("pick_place", task_params={"objects": "banana_bowl"})
    message = str(err.value)
    assert "objects" in message and "banana_bowl" in message
    for name in pp.OBJECTS_NAMES:
        assert name in message
    assert "\n" not in message
    with pytest.raises(UserInputError, match="unknown parameter 'colour'"):
        TaskScene("pick_place", task_params={"colour": "red"})


def test_preview_renders_a_variant_in_both_regions(tmp_path):
    for region in ("id", "ood"):
        out = tmp_path / f"tape_{region}.png"
        assert main(["tasks", "preview", "pick_place", "--param", "objects=tape_box", "--region", region,
                     "--seed", "2", "--out", str(out)]) == 0
        assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        data = json.loads(out.with_suffix(".json").read_text())
        assert data["params"] == {"objects": "tape_box"} and data["region"] == region
        assert set(data["layout"]) == {"object", "container"}
        assert [ph["phase"] for ph in data["plan"]][:2] == ["approach", "grasp"]


def test_bad_params_on_the_command_line_exit_2_with_one_line(tmp_path, capsys):
    out = str(tmp_path / "a.png")
    assert main(["tasks", "preview", "pick_place", "--param", "objects=banana", "--out", out]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error:") and "objects" in err and "tape_box" in err and "\n" not in err
    assert main(["tasks", "preview", "pick_place", "--param", "objects", "--out", out]) == 2
    assert "KEY=VALUE" in capsys.readouterr().err
    assert main(["record-demos", "pick_place", "--region", "moon", "--out", str(tmp_path / "d.zarr")]) == 2
    assert "moon" in capsys.readouterr().err


def test_record_demos_takes_a_region_and_a_variant(tmp_path):
    from hitl_study.policy.dataset import load_demonstrations

    out = tmp_path / "tape_ood.zarr"
    assert main(["record-demos", "pick_place", "--param", "objects=tape_box", "--region", "ood",
                 "--episodes", "1", "--frames", "4", "--out", str(out)]) == 0
    demos = load_demonstrations(out)
    provenance = demos.attrs["provenance"]
    assert provenance["task_params"] == {"objects": "tape_box"} and provenance["region"] == "ood"
    assert demos.task_objects == ["object", "container"] and demos.n_steps == 4


def test_a_protocol_names_the_file_line_and_key_of_a_bad_variant(tmp_path):
    from hitl_study.study.preflight import validate_protocol

    path = tmp_path / "stage2.yaml"
    text = ("study: stage2\nmethods:\n  - controller: cartesian\ntasks:\n  - task: pick_place\n"
            "    params: {objects: apple_basket}\n  - task: pick_place\n    name: tape\n"
            "    params:\n      objects: tape_bx\n  - task: recycle\ntrials_per_block: 1\n")
    path.write_text(text)
    with pytest.raises(UserInputError) as err:
        validate_protocol(path, checkpoints=None)
    assert err.value.path == str(path) and err.value.line == 10 and err.value.key == "tasks.1.params.objects"
    assert "tape_bx" in str(err.value) and "tape_box" in str(err.value)
    path.write_text(text.replace("tape_bx", "tape_box"))
    loaded = validate_protocol(path, checkpoints=None)
    assert [t.params for t in loaded.protocol.tasks] == [{"objects": "apple_basket"},
                                                         {"objects": "tape_box"}, {}]
