"""Recycling: three cans lying at different angles go, all of them, into a cardboard box at the side."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from hitl_study.registry import TASKS
from hitl_study.sim import household
from hitl_study.sim import quaternions as Q
from hitl_study.sim.tasks.base import (
    Region,
    Task,
    down_quaternion,
    nearest_symmetric_yaw,
    sample_separated,
    tilt_deg,
)
from hitl_study.types import Phase
from hitl_study.view import GuiView

CAN_RADIUS, CAN_LENGTH = 0.033, 0.115  # a 330 ml drinks can
CAN_MASS = 0.03
CANS = ("red can", "silver can", "blue can")
CAN_COLOURS = ((0.8, 0.1, 0.1, 1), (0.75, 0.75, 0.78, 1), (0.1, 0.3, 0.8, 1))
# the can lies on one of its prism's faces: its axis this high above the table
CAN_REST_Z = CAN_RADIUS * float(np.cos(np.pi / household.CAN_SIDES))
BOX_INNER_X, BOX_INNER_Y, BOX_HEIGHT, BOX_WALL = 0.28, 0.22, 0.10, 0.01
BOX_MASS = 0.4
# the box stands at the robot's right-hand side of the workspace, clear of every can region
BOX_XY = (0.47, -0.36)
SLOT_X = (-0.07, 0.0, 0.07)  # drop spots along the box's x axis; a can is dropped lying along y
CAN_SPACING = 0.065  # anchor discs: two cans this far apart twice never touch, whatever their yaws
CARRY_Z = 0.22  # TCP height while carrying: the can's underside clears the box walls
DROP_CLEARANCE = 0.03  # a dropped can's underside above the walls
HOVER = 0.08
UP = (0.0, 0.0, 1.0)

ID_LO, ID_HI = (0.42, -0.10), (0.58, 0.20)
REGIONS = {
    "id": Region(ID_LO, ID_HI),
    # 8 cm around the in-distribution rectangle, less on the box's side (6 cm), so that no can
    # starts within 2 cm of the box's wall
    "ood": Region((0.34, -0.16), (0.66, 0.28), ID_LO, ID_HI),
}


def lying_quaternion(yaw: float) -> np.ndarray:
    """A can lying with its axis (local z) horizontal at heading ``yaw`` (rad)."""
    return (Rotation.from_euler("z", yaw) * Rotation.from_euler("y", np.pi / 2)).as_quat()


@TASKS.register("recycle")
class Recycle(Task):
    """Three cans lying at different angles and an open cardboard box at the side of the workspace.

    Success: every can's centre is inside the box (within its floor, below the top of its walls),
    the box stands and the gripper holds none.
    """

    name = "recycle"
    view = GuiView(distance_m=1.0, target=(0.47, -0.08, 0.06))  # the cans and the box in view
    movable = CANS
    anchors = CANS
    upright = ("box",)
    prompts = {"red can": "red drinks can", "silver can": "silver drinks can",
               "blue can": "blue drinks can", "box": "open cardboard box"}
    regions = REGIONS

    def _create(self, client: int) -> dict[str, int]:
        bodies = {n: household.can(client, CAN_RADIUS, CAN_LENGTH, CAN_MASS, c)
                  for n, c in zip(CANS, CAN_COLOURS)}
        bodies["box"] = household.open_box(client, BOX_INNER_X, BOX_INNER_Y, BOX_HEIGHT, BOX_WALL,
                                           BOX_MASS, (0.66, 0.5, 0.32, 1))
        return bodies

    def _layout(self, rng: np.random.Generator, region: Region) -> dict[str, tuple]:
        spots = sample_separated(rng, region, [CAN_SPACING] * len(CANS))
        # three headings 60 deg apart (a can's heading repeats every 180 deg): each lies at its own angle
        yaws = rng.uniform(0.0, np.pi) + np.pi / 3 * rng.permutation(len(CANS))
        poses = {"box": ((*BOX_XY, 0.0), (0.0, 0.0, 0.0, 1.0))}
        for can, xy, yaw in zip(CANS, spots, yaws):
            poses[can] = ((*xy, CAN_REST_Z + 0.001), tuple(lying_quaternion(yaw)))
        return poses

    def _in_box(self, position: np.ndarray) -> np.ndarray:
        """``position`` in the box's frame."""
        box_pos, box_quat = self.pose("box")
        return Q.apply(Q.conjugate(Q.normalized(box_quat)), position - box_pos)

    def in_target(self, obj: str) -> bool:
        local = self._in_box(self.pose(obj)[0])
        inside = abs(local[0]) < BOX_INNER_X / 2 and abs(local[1]) < BOX_INNER_Y / 2
        return bool(inside and 0.0 < local[2] < BOX_HEIGHT)

    def status_success(self) -> bool:
        return (self.world.grasped_object() is None and all(self.in_target(c) for c in CANS)
                and tilt_deg(self.pose("box")[1]) < 20.0)

    def _free_slots(self) -> list[np.ndarray]:
        """Drop spots (base-frame xy) no can in the box lies near yet."""
        box_pos, box_quat = self.pose("box")
        slots = [box_pos[:2] + Q.apply(Q.normalized(box_quat), (x, 0.0, 0.0))[:2] for x in SLOT_X]
        placed = [self.pose(c)[0][:2] for c in CANS if self.in_target(c)]
        return [s for s in slots if all(np.linalg.norm(s - c) > 0.045 for c in placed)]

    def plan(self) -> list[Phase]:
        held = self.world.grasped_object()
        todo = [c for c in CANS if not self.in_target(c) or c == held]
        box_pos = self.pose("box")[0]
        # the can in the hand first, then the one nearest the box: the hand never crosses the others
        todo.sort(key=lambda c: (c != held, np.linalg.norm(self.pose(c)[0][:2] - box_pos[:2])))
        phases: list[Phase] = []
        for can, slot in zip(todo, self._free_slots()):
            phases += self._can_phases(can, slot, can == held)
        return phases

    def _can_phases(self, can: str, slot: np.ndarray, held: bool) -> list[Phase]:
        """Grasp (unless ``held``), lift, carry over ``slot`` turned along the box's y axis, drop."""
        robot = self.world.robot
        phases: list[Phase] = []
        if held:
            tcp, tool_q = robot.ee_pose()
            lift_pos = np.array([tcp[0], tcp[1], max(tcp[2], CARRY_Z)])
        else:
            pos, quat = self.pose(can)
            axis = Q.apply(Q.normalized(quat), UP)
            # the fingers close across the can: the tool's x axis along the can's axis
            tool_q = down_quaternion(nearest_symmetric_yaw(np.arctan2(axis[1], axis[0]), np.pi))
            lift_pos = np.array([pos[0], pos[1], CARRY_Z])
            phases += [
                Phase("approach", can, pos + [0.0, 0.0, HOVER], tool_q, "open", 0.01, 10.0),
                Phase("grasp", can, pos.copy(), tool_q, "close", 0.006, 10.0),
            ]
        # dropped lying along the box's y axis, side by side with the others; the turn's sign is free
        box_y = Q.apply(Q.normalized(self.pose("box")[1]), (0.0, 1.0, 0.0))
        drop_q = down_quaternion(nearest_symmetric_yaw(float(np.arctan2(box_y[1], box_y[0])), np.pi))
        drop_z = self.pose("box")[0][2] + BOX_HEIGHT + CAN_RADIUS + DROP_CLEARANCE
        phases += [
            Phase("lift", can, lift_pos, tool_q, None, 0.02, 15.0),
            Phase("transport", can, np.array([slot[0], slot[1], CARRY_Z]), drop_q, None, 0.015, 10.0),
            Phase("place", can, np.array([slot[0], slot[1], drop_z]), drop_q, None, 0.01, 10.0),
            Phase("release", can, np.array([slot[0], slot[1], drop_z]), drop_q, "open", 0.02, 15.0),
        ]
        return phases
