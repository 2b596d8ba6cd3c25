"""Stage-2 pour and scoop tasks: each success / spill rule met by a scripted motion, and broken by one.

The robot is driven directly (P-control on the task's own plan phases, on the error of the point
a phase watches: the bottle's mouth, the scoop), headless; a motion that should spill is the same
plan with its last phase moved off the target.
"""

import numpy as np
import pytest

from hitl_study.registry import TASKS
from hitl_study.sim import quaternions as Q
from hitl_study.sim.particles import SPILL_SETTLE_S, SpillTracker, Volume, inside, packed_in_cylinder
from hitl_study.sim.preview import preview_data
from hitl_study.sim.scene import TaskScene
from hitl_study.sim.tasks import pour, scoop
from hitl_study.sim.tasks.base import RESET_REASONS, tilt_deg
from hitl_study.operators.demonstrator import record_episode
from hitl_study.operators.moving import phase_errors
from hitl_study.types import Phase, TwistCommand


def phase_command(scene, phase: Phase) -> tuple[TwistCommand, bool]:
    """Twist towards ``phase`` (its anchor's error, turning at 1/s) and whether it is reached."""
    state = scene.robot_state()
    e_p, e_r = phase_errors(phase, state, symmetric=False)
    if np.hypot(e_p[0], e_p[1]) > 0.02:
        e_p[2] = max(e_p[2], 0.0)  # down only once above the target: nothing swept off the table
    reached = (np.linalg.norm(e_p) < phase.position_tolerance_m
               and np.degrees(np.linalg.norm(e_r)) < phase.orientation_tolerance_deg)
    grip, grip_ok = 0.0, True
    if phase.gripper == "close" and reached:
        grip, grip_ok = -1.0, state.grasped_object == phase.object
    return TwistCommand(linear=2.0 * e_p, angular=1.0 * e_r, gripper=grip), reached and grip_ok


def follow(scene, max_s: float, until=None, replace=None) -> None:
    """Follow the plan's first phase not yet reached, re-planned every tick.

    ``until(plan)`` stops early; ``replace(phase)`` swaps a phase for another (a motion that
    misses). Reached phases are forgotten when the plan's phases change (a new stage).
    """
    done: set = set()
    keys: list = []
    while scene.time_s < max_s:
        status = scene.status()
        if status.success or status.required_reset:
            return
        plan = scene.plan()
        if until is not None and until(plan):
            return
        if [(ph.name, ph.object) for ph in plan] != keys:
            keys, done = [(ph.name, ph.object) for ph in plan], set()
        todo = [ph for ph in plan if (ph.name, ph.object) not in done]
        if not todo:
            scene.step(TwistCommand())
            continue
        phase = replace(todo[0]) if replace is not None else todo[0]
        cmd, reached = phase_command(scene, phase)
        if reached:
            done.add((phase.name, phase.object))
        scene.step(cmd)


def settle(scene, seconds: float) -> None:
    for _ in range(int(seconds * scene.world.control_hz)):
        scene.step(TwistCommand())


@pytest.fixture(scope="module")
def pour_scene():
    s = TaskScene("pour", seed=0)
    yield s
    s.close()


@pytest.fixture(scope="module")
def scoop_scene():
    s = TaskScene("scoop", seed=0)
    yield s
    s.close()


# ----------------------------------------------------------------------- particles


def test_packed_spheres_fill_the_cylinder_without_overlap():
    pts = packed_in_cylinder(30, 0.0075, 0.025, 0.008, (0.5, 0.1), np.random.default_rng(0))
    assert pts.shape == (30, 3)
    d = np.linalg.norm(pts[:, None] - pts[None], axis=-1) + np.eye(30)
    assert d.min() >= 2 * 0.0075  # no two spheres start inside each other
    assert np.hypot(pts[:, 0] - 0.5, pts[:, 1] - 0.1).max() <= 0.025 - 0.0075
    assert pts[:, 2].min() == pytest.approx(0.008 + 0.0075 * 1.02)


def test_volume_inside_follows_the_container_pose():
    vol = Volume(bottom=0.0, top=0.1, radius=0.05)
    # a cup turned upside down about x at (1, 0, 0.1): its inside is now below its origin
    upside_down = Q.from_rotvec(np.array([np.pi, 0.0, 0.0]))
    pts = np.array([[1.0, 0.0, 0.05], [1.0, 0.0, 0.15], [1.06, 0.0, 0.05]])
    assert inside(pts, vol, (1.0, 0.0, 0.1), upside_down).tolist() == [True, False, False]
    box = Volume(bottom=-0.01, top=0.02, half_xy=(0.03, 0.02), centre_xy=(0.1, 0.0))
    assert inside(np.array([[0.12, 0.01, 0.0], [0.14, 0.0, 0.0]]), box, (0, 0, 0), (0, 0, 0, 1)).tolist() \
        == [True, False]


def test_spill_needs_rest_outside_for_the_settle_time_and_sticks():
    tracker = SpillTracker(3)
    dt = 1 / 30
    for _ in range(int(SPILL_SETTLE_S / dt) + 1):
        # 0: at rest outside; 1: falling outside; 2: at rest inside
        tracker.update(np.array([False, False, True]), np.array([0.0, 0.8, 0.0]), dt)
    assert tracker.spilled.tolist() == [True, False, False]
    tracker.update(np.array([True, True, True]), np.zeros(3), dt)  # knocked back in: still spilled
    assert tracker.n_spilled == 1
    # falling past the table's edge it never comes to rest: spilled at once
    tracker.update(np.array([False, False, True]), np.array([0.0, 3.0, 0.0]), dt,
                   lost=np.array([False, True, False]))
    assert tracker.spilled.tolist() == [True, True, False]


# ----------------------------------------------------------------------- registration, preview


def test_stage2_tasks_are_registered_with_prompts_and_spill_reset():
    assert {"pour", "scoop"} <= set(TASKS.names())
    assert "spilled" in RESET_REASONS
    assert set(pour.Pour().prompts) == {"bottle", "red cup"}
    assert {"spoon", "green pot", "white bowl", "beans"} <= set(scoop.Scoop().segmentation_prompts())


@pytest.mark.parametrize("task", ["pour", "scoop"])
def test_layouts_fall_in_their_regions_and_ood_outside_id(task):
    for region in ("id", "ood"):
        for seed in range(3):
            with TaskScene(task, seed=seed, region=region) as scene:
                data = preview_data(scene)
                regions = scene.task.regions
                for obj in scene.task.anchors:
                    xy = data["layout"][obj]["position"][:2]
                    assert regions[region].contains(xy)
                    assert (region == "id") == regions["id"].contains(xy)
                assert data["status"] == {"success": False, "required_reset": None}
                assert data["plan"][0]["phase"] == "approach"


# ----------------------------------------------------------------------- pour


def test_pour_into_the_cup_succeeds(pour_scene):
    scene = pour_scene
    scene.reset(0)
    follow(scene, 60.0)
    counts = scene.task.counts()
    assert scene.status().success, counts
    assert scene.task.inverted_seen
    assert counts["cup"] >= 0.6 * counts["total"] and counts["spilled"] <= 3


def test_pour_beside_the_cup_spills(pour_scene):
    scene = pour_scene
    scene.reset(0)
    cup = scene.world.object_pose("red cup")[0]

    def beside(phase: Phase) -> Phase:
        if phase.name != "pour":
            return phase
        away = phase.target_position[:2] - cup[:2]
        away = 0.16 * away / np.linalg.norm(away)  # the mouth 16 cm further from the cup
        return Phase("pour", "bottle", phase.target_position + [away[0], away[1], 0.0],
                     phase.target_quaternion, None, 0.015, 8.0)

    follow(scene, 60.0, replace=beside)
    status, counts = scene.status(), scene.task.counts()
    assert not status.success
    assert status.required_reset == "spilled", counts
    assert counts["spilled"] > 3 and counts["cup"] < 0.6 * counts["total"]


def test_pour_not_fully_inverted_is_no_success(pour_scene):
    scene = pour_scene
    scene.reset(0)

    def short_turn(phase: Phase) -> Phase:
        if phase.name != "pour":
            return phase
        plan = scene.plan()
        tilted = next((ph.target_quaternion for ph in plan if ph.name == "orient"), None)
        if tilted is None:
            return phase
        # 120 deg from upright, the same way round as the plan's turn (45 deg -> 180 deg)
        turn = Q.as_rotvec(Q.compose(Q.conjugate(tilted), phase.target_quaternion))
        q = Q.compose(tilted, Q.from_rotvec(turn * (75.0 / 135.0)))
        return Phase("pour", "bottle", phase.target_position, q, None, 0.015, 8.0)

    follow(scene, 40.0, replace=short_turn)
    settle(scene, 2.0)
    counts = scene.task.counts()
    assert tilt_deg(scene.world.object_pose("bottle")[1]) < pour.INVERTED_DEG
    assert not scene.task.inverted_seen and not scene.status().success, counts


def test_pour_bottle_knocked_over_is_a_required_reset(pour_scene):
    scene = pour_scene
    scene.reset(1)
    pos, _ = scene.world.object_pose("bottle")
    lying = Q.from_rotvec(np.array([np.pi / 2, 0.0, 0.0]))
    scene.world.set_object_pose("bottle", pos + [0.0, 0.0, pour.BOTTLE_OUTER], lying)
    settle(scene, 1.0)
    assert scene.status().required_reset == "knocked_over"


# ----------------------------------------------------------------------- scoop


def demonstrate(scene, seed: int, replace=None):
    """The scripted demonstrator on layout ``seed``, its plan's phases passed through ``replace``."""
    plan = scene.plan
    if replace is not None:
        scene.plan = lambda: [replace(ph) for ph in plan()]
    try:
        return record_episode(scene, seed, timeout_s=70.0)
    finally:
        scene.plan = plan


def test_scoop_into_the_bowl_succeeds(scoop_scene):
    # the spoon's push through the beans needs the demonstrator's slower, anchored motion: the
    # plain P-follower's scoop comes up empty
    episode = demonstrate(scoop_scene, 0)
    counts = scoop_scene.task.counts()
    assert episode.success and scoop_scene.status().success, counts
    assert counts["load"] >= 3 and counts["bowl"] >= 0.6 * counts["load"]


def test_scoop_tipped_onto_the_table_spills(scoop_scene):
    scene = scoop_scene
    scene.reset(0)
    pot, bowl = (scene.world.object_pose(n)[0] for n in ("green pot", "white bowl"))
    # the spot on the table farthest from both containers, within reach
    spots = [np.array([x, y]) for x in np.arange(0.40, 0.62, 0.02) for y in np.arange(-0.25, 0.26, 0.02)]
    spot = max(spots, key=lambda s: min(np.linalg.norm(s - pot[:2]), np.linalg.norm(s - bowl[:2])))

    def on_table(phase: Phase) -> Phase:
        if phase.name not in ("pour", "transport") or scene.task.load < scene.task.min_load:
            return phase
        shift = spot - bowl[:2]
        return Phase(phase.name, "spoon", phase.target_position + [shift[0], shift[1], 0.0],
                     phase.target_quaternion, None, phase.position_tolerance_m,
                     phase.orientation_tolerance_deg, anchor=phase.anchor)

    episode = demonstrate(scene, 0, on_table)
    settle(scene, 1.0)
    status, counts = scene.status(), scene.task.counts()
    assert counts["load"] >= 3, counts
    assert not episode.success and counts["bowl"] == 0
    assert status.required_reset == "spilled" and counts["spilled"] > 2, (status, counts)
