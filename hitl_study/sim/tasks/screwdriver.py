"""Screwdriver: pick a screwdriver off the table and put it, handle up, into a hollow cylinder."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from hitl_study.registry import TASKS
from hitl_study.sim import quaternions as Q
from hitl_study.view import GuiView
from hitl_study.sim import shapes
from hitl_study.sim.tasks.base import (
    Region,
    Task,
    down_quaternion,
    nearest_symmetric_yaw,
    sample_separated,
    tilt_deg,
)
from hitl_study.types import Phase

HANDLE_RADIUS, HANDLE_LENGTH = 0.015, 0.10
SHAFT_RADIUS, SHAFT_LENGTH = 0.0035, 0.10
SCREWDRIVER_MASS = 0.12
TUBE_OUTER, TUBE_INNER, TUBE_HEIGHT = 0.045, 0.033, 0.12
TUBE_MASS = 0.35
HANDLE_UP_DEG = 35.0  # largest lean of the screwdriver still counted as "handle up"
HOVER = 0.08
HANDLE_SPREAD_DEG = 80.0
MAX_OFF_RADIAL_DEG = 60.0  # the upright gripper's heading, from radially outwards at the tube
UP = (0.0, 0.0, 1.0)


def _tool_for_object(obj_quat: np.ndarray, rel_quat: np.ndarray) -> np.ndarray:
    # object = tool * rel  =>  tool = object * rel^-1
    return Q.compose(obj_quat, Q.conjugate(rel_quat))


def _facing_away(tool: np.ndarray, at: np.ndarray) -> np.ndarray:
    """``tool`` (a quaternion) turned about the vertical, if need be, so the gripper points away from the base.

    Held handle up, the screwdriver may turn freely about its own (vertical) axis. The heading the
    grasp leaves can be up to ~110 deg off the radial direction at the tube, and there the Gen3's
    sixth joint is within a few degrees of its limit (3 deg of orientation error stalled the
    transport). The tool is turned just enough to point within ``MAX_OFF_RADIAL_DEG`` of radially
    outwards: no turn at all for most layouts, the least extra turn for the others.
    """
    approach = Q.apply(tool, UP)
    if np.hypot(approach[0], approach[1]) < 1e-6:
        return tool
    off = np.angle(np.exp(1j * (np.arctan2(approach[1], approach[0]) - np.arctan2(at[1], at[0]))))
    limit = np.radians(MAX_OFF_RADIAL_DEG)
    return Q.compose(Q.from_yaw(np.clip(off, -limit, limit) - off), tool)


def make_screwdriver(client: int) -> int:
    """The 20 cm screwdriver (yellow handle) of the task, lying at the origin."""
    return shapes.screwdriver(client, HANDLE_RADIUS, HANDLE_LENGTH, SHAFT_RADIUS, SHAFT_LENGTH,
                              SCREWDRIVER_MASS, (0.95, 0.8, 0.1, 1))


def make_tube(client: int) -> int:
    """The 12 cm open grey tube of the task, standing at the origin."""
    return shapes.hollow_cylinder(client, TUBE_OUTER, TUBE_INNER, TUBE_HEIGHT, TUBE_MASS,
                                  (0.55, 0.57, 0.6, 1))


def layout_poses(rng: np.random.Generator, region: Region) -> tuple[tuple, tuple]:
    """(position, quaternion) of the lying screwdriver and of the standing tube for one seed."""
    driver_xy, tube_xy = sample_separated(rng, region, [0.11, TUBE_OUTER + 0.03], tall=[False, True])
    # the handle points away from the robot (within +-80 deg of the radial direction), so a top
    # grasp turned handle-up leaves the gripper pointing outwards, not back at the robot
    yaw = np.arctan2(driver_xy[1], driver_xy[0]) + rng.uniform(-1.0, 1.0) * np.radians(HANDLE_SPREAD_DEG)
    # lying down: local z (tip -> handle) horizontal at heading ``yaw``
    quat = (Rotation.from_euler("z", yaw) * Rotation.from_euler("y", np.pi / 2)).as_quat()
    return ((*driver_xy, HANDLE_RADIUS + 0.001), tuple(quat)), ((*tube_xy, 0.0), (0, 0, 0, 1))


def tip_position(driver_pose: tuple) -> np.ndarray:
    """Shaft tip position in the base frame of a screwdriver at ``(position, quaternion)``."""
    pos, quat = driver_pose
    return pos + Q.apply(Q.normalized(quat), (0.0, 0.0, -SHAFT_LENGTH))


def handle_up_in_tube(driver_pose: tuple, tube_pose: tuple) -> bool:
    """The shaft tip inside the tube's bore and the screwdriver within 35 deg of handle up."""
    tube_pos, tube_quat = tube_pose
    tip = Q.apply(Q.conjugate(Q.normalized(tube_quat)), tip_position(driver_pose) - tube_pos)
    inside = np.hypot(tip[0], tip[1]) < TUBE_INNER and -0.005 < tip[2] < TUBE_HEIGHT
    return bool(inside and tilt_deg(driver_pose[1]) < HANDLE_UP_DEG)


def handle_up_plan(world, driver: str, tube: str) -> list[Phase]:
    """Phases that put the object ``driver`` (a screwdriver) handle up into the object ``tube``.

    Grasp the handle from above, lift, turn it handle up, carry it over the tube and lower it in;
    from the current poses (a screwdriver already in the hand is carried on as held).
    """
    # quaternion arithmetic of hitl_study.sim.quaternions: scipy's results, bit for bit, at a
    # fraction of the cost of building Rotation objects every tick
    robot = world.robot
    pos, quat = world.object_pose(driver)
    obj_q = Q.normalized(quat)
    phases: list[Phase] = []
    # one grasp yaw only (no ``yaw_period``): the other one turns the tool upside down when the
    # handle goes up, and the wrist then meets its limits on the way to the tube
    if world.grasped_object() == driver:
        tcp, tcp_quat = robot.ee_pose()
        tool_q = Q.normalized(tcp_quat)
        lift_pos = np.array([tcp[0], tcp[1], max(tcp[2], 0.25)])
    else:
        axis = Q.apply(obj_q, UP)
        handle = pos + axis * HANDLE_LENGTH / 2
        yaw = nearest_symmetric_yaw(np.arctan2(axis[1], axis[0]), np.pi)
        tool_q = Q.normalized(down_quaternion(yaw))
        tcp = handle
        lift_pos = handle + [0.0, 0.0, 0.25]
        phases += [
            Phase("approach", driver, handle + [0.0, 0.0, HOVER], tool_q.copy(), "open", 0.01, 10.0),
            Phase("grasp", driver, handle.copy(), tool_q.copy(), "close", 0.006, 10.0),
        ]
    # object pose relative to the tool, fixed while held
    tool_inv = Q.conjugate(tool_q)
    rel_q = Q.compose(tool_inv, obj_q)
    rel_pos = Q.apply(tool_inv, pos - tcp)
    upright = Q.compose(Q.align(Q.apply(obj_q, UP)), obj_q)
    tube_pos, _ = world.object_pose(tube)
    tool_up = _facing_away(_tool_for_object(upright, rel_q), tube_pos)

    def tcp_for_tip(tip_z: float) -> np.ndarray:
        obj_pos = np.array([tube_pos[0], tube_pos[1], tip_z + SHAFT_LENGTH])
        return obj_pos - Q.apply(tool_up, rel_pos)

    above = tcp_for_tip(tube_pos[2] + TUBE_HEIGHT + 0.04)
    inserted = tcp_for_tip(tube_pos[2] + 0.03)
    # the tolerances are what the physics allows a hand-aimed shaft: centred within the
    # descent's 1 cm, the tip 15 cm below the hand clears the bore's rim up to a lean of
    # asin((29.5 - 10) / 150) = 7.5 deg, and up to 11 deg centred exactly (docs/simulation.md)
    phases += [
        Phase("lift", driver, lift_pos, tool_q.copy(), None, 0.02, 15.0),
        Phase("orient", driver, lift_pos, tool_up, None, 0.03, 8.0),
        Phase("transport", driver, above, tool_up, None, 0.01, 8.0),
        Phase("insert", driver, inserted, tool_up, None, 0.01, 10.0),
        Phase("release", driver, inserted, tool_up, "open", 0.02, 15.0),
    ]
    return phases


@TASKS.register("screwdriver")
class Screwdriver(Task):
    """A 20 cm screwdriver lying on the table and a 12 cm open tube (6.6 cm bore).

    Success: the shaft tip is inside the tube's bore, the screwdriver leans at most 35 deg from
    vertical with the handle up, the tube stands, and the gripper has let go.
    """

    name = "screwdriver"
    view = GuiView(target=(0.47, 0.0, 0.08))  # the participant's framing of this task's objects
    movable = ("screwdriver",)
    anchors = ("screwdriver", "cylinder")
    upright = ("cylinder",)
    prompts = {"screwdriver": "screwdriver with a yellow handle", "cylinder": "grey hollow cylinder"}

    def _create(self, client: int) -> dict[str, int]:
        return {"screwdriver": make_screwdriver(client), "cylinder": make_tube(client)}

    def _layout(self, rng: np.random.Generator, region: Region) -> dict[str, tuple]:
        driver, tube = layout_poses(rng, region)
        return {"screwdriver": driver, "cylinder": tube}

    def axis(self) -> np.ndarray:
        """Unit vector from tip to handle in the base frame."""
        return Q.apply(Q.normalized(self.pose("screwdriver")[1]), UP)

    def tip(self) -> np.ndarray:
        """Shaft tip position in the base frame."""
        return tip_position(self.pose("screwdriver"))

    def in_target(self, obj: str) -> bool:
        return handle_up_in_tube(self.pose("screwdriver"), self.pose("cylinder"))

    def status_success(self) -> bool:
        return (self.world.grasped_object() is None and self.in_target("screwdriver")
                and tilt_deg(self.pose("cylinder")[1]) < 20.0)

    def plan(self) -> list[Phase]:
        if self.status_success():
            return []
        return handle_up_plan(self.world, "screwdriver", "cylinder")
