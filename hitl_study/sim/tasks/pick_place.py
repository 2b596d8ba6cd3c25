"""Pick and place, one task with object variants: an object goes into a container.

The variants (``objects=``) are those of the thesis' generalization test of one policy trained on
the tennis ball and the mug: ``ball_mug`` (the training pair), ``apple_basket``, ``tape_box`` (the
gripper must turn down to a thin object) and ``screwdriver_cylinder`` (turn down for the handle,
then hold it vertical; the stage-1 screwdriver task's objects and plan). Every variant names its
two objects by their roles, ``object`` and ``container``: the segmentation prompts, the task
objects of a HITL-HGD policy and the columns of the logged state are the same in all of them, so
one policy runs on every variant (docs/stage2_tasks.md).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np
from scipy.spatial.transform import Rotation

from hitl_study.registry import TASKS
from hitl_study.sim import household
from hitl_study.sim import quaternions as Q
from hitl_study.sim import shapes
from hitl_study.sim.tasks import screwdriver
from hitl_study.sim.tasks.base import Region, Task, sample_separated, tilt_deg
from hitl_study.types import Phase
from hitl_study.view import GuiView

OBJECT, CONTAINER = "object", "container"  # the role names, the same in every variant
ObjectsName = Literal["ball_mug", "apple_basket", "tape_box", "screwdriver_cylinder"]
OBJECTS_NAMES: tuple[str, ...] = get_args(ObjectsName)
DEFAULT_OBJECTS = "ball_mug"
HOVER = 0.10
CARRY_Z = 0.25  # TCP height while carrying: any object clears any container's rim
UPRIGHT_DEG = 20.0  # a container leaning more than this does not count as holding the object


@dataclass(frozen=True)
class RoundOpening:
    """A round container's inner floor, radius m."""

    radius: float

    def contains(self, local_xy) -> bool:
        return bool(np.hypot(local_xy[0], local_xy[1]) < self.radius)


@dataclass(frozen=True)
class RectOpening:
    """A rectangular container's inner floor, half sizes along its x and y axes, m."""

    half_x: float
    half_y: float

    def contains(self, local_xy) -> bool:
        return bool(abs(local_xy[0]) < self.half_x and abs(local_xy[1]) < self.half_y)


def grasp_quaternion(toward_xy, pitch_deg: float) -> np.ndarray:
    """Tool orientation pointing at an object at ``toward_xy`` from above, ``pitch_deg`` below horizontal.

    The approach axis (tool z) points radially away from the base, tilted down by ``pitch_deg``
    (90: straight down); the fingers (tool y) close horizontally, across the radial direction.

    Returns
    -------
    ndarray, shape (4,)
        xyzw quaternion.
    """
    radial = np.array([toward_xy[0], toward_xy[1], 0.0])
    radial /= np.linalg.norm(radial)
    pitch = np.radians(pitch_deg)
    approach = np.cos(pitch) * radial + np.array([0.0, 0.0, -np.sin(pitch)])
    fingers = np.array([radial[1], -radial[0], 0.0])
    rotation = np.column_stack([np.cross(fingers, approach), fingers, approach])
    return Rotation.from_matrix(rotation).as_quat()


@dataclass(frozen=True)
class DropIn:
    """An object grasped across its middle, carried over an open container and let go into it.

    Attributes
    ----------
    object_prompt, container_prompt : str
        What the two objects look like (the segmentation prompts' descriptions).
    make_object, make_container : callable
        ``f(client) -> body id``.
    object_rest_z : float
        Height of the object's origin (its centre) resting on the table, m.
    object_radius : float
        How far the object reaches below its centre, m.
    object_footprint, container_footprint : float
        Radii of the discs kept apart in a layout, m.
    container_tall : bool
        Keep the container out from under the home pose's arm.
    container_yaw_deg : float
        The container's heading is drawn from +- this.
    opening : RoundOpening or RectOpening
        The container's inner floor.
    rim_height : float
        Height of the container's rim above its bottom, m.
    pitch_deg : float
        The grasp's tilt below horizontal (90: straight down).
    grasp_tolerance_m : float
        How close to the object's centre the open fingers must come down (the gap each side).
    """

    object_prompt: str
    container_prompt: str
    make_object: Callable[[int], int]
    make_container: Callable[[int], int]
    object_rest_z: float
    object_radius: float
    object_footprint: float
    container_footprint: float
    container_tall: bool
    container_yaw_deg: float
    opening: RoundOpening | RectOpening
    rim_height: float
    pitch_deg: float
    grasp_tolerance_m: float
    release_clearance: float = 0.015

    def create(self, client: int) -> dict[str, int]:
        return {OBJECT: self.make_object(client), CONTAINER: self.make_container(client)}

    def layout(self, rng: np.random.Generator, region: Region) -> dict[str, tuple]:
        obj_xy, box_xy = sample_separated(rng, region, [self.object_footprint, self.container_footprint],
                                          tall=[False, self.container_tall])
        yaw = np.radians(rng.uniform(-1.0, 1.0) * self.container_yaw_deg)
        return {OBJECT: ((*obj_xy, self.object_rest_z + 0.001), (0.0, 0.0, 0.0, 1.0)),
                CONTAINER: ((*box_xy, 0.0), tuple(Q.from_yaw(yaw)))}

    def in_target(self, world) -> bool:
        box_pos, box_quat = world.object_pose(CONTAINER)
        local = Q.apply(Q.conjugate(Q.normalized(box_quat)), world.object_pose(OBJECT)[0] - box_pos)
        return self.opening.contains(local) and 0.0 < local[2] < self.rim_height

    def plan(self, world) -> list[Phase]:
        pos, _ = world.object_pose(OBJECT)
        phases: list[Phase] = []
        if world.grasped_object() == OBJECT:
            tcp, tool_q = world.robot.ee_pose()
            lift_pos = np.array([tcp[0], tcp[1], max(tcp[2], CARRY_Z)])
        else:
            tool_q = grasp_quaternion(pos[:2], self.pitch_deg)
            tcp = pos.copy()
            # back off along the approach axis: above the object, on the robot's side of it
            approach = Q.apply(tool_q, (0.0, 0.0, 1.0))
            lift_pos = np.array([pos[0], pos[1], CARRY_Z])
            tol = self.grasp_tolerance_m
            phases += [
                Phase("approach", OBJECT, pos - HOVER * approach, tool_q, "open", tol, 10.0),
                Phase("grasp", OBJECT, pos.copy(), tool_q, "close", tol, 10.0),
            ]
        held_offset = pos - tcp  # where the object hangs from the TCP, base frame, while carried
        box_pos, _ = world.object_pose(CONTAINER)
        drop_z = box_pos[2] + self.rim_height + self.object_radius + self.release_clearance
        above = np.array([box_pos[0], box_pos[1], CARRY_Z]) - [*held_offset[:2], 0.0]
        drop = np.array([box_pos[0], box_pos[1], drop_z]) - held_offset
        phases += [
            Phase("lift", OBJECT, lift_pos, tool_q, None, 0.02, 15.0),
            Phase("transport", OBJECT, above, tool_q, None, 0.015, 10.0),
            Phase("place", OBJECT, drop, tool_q, None, 0.006, 10.0),
            Phase("release", OBJECT, drop, tool_q, "open", 0.02, 15.0),
        ]
        return phases


@dataclass(frozen=True)
class HandleUp:
    """The stage-1 screwdriver and tube as ``object`` and ``container`` (docs/simulation.md)."""

    object_prompt: str = "screwdriver with a yellow handle"
    container_prompt: str = "grey hollow cylinder"

    def create(self, client: int) -> dict[str, int]:
        return {OBJECT: screwdriver.make_screwdriver(client), CONTAINER: screwdriver.make_tube(client)}

    def layout(self, rng: np.random.Generator, region: Region) -> dict[str, tuple]:
        driver, tube = screwdriver.layout_poses(rng, region)
        return {OBJECT: driver, CONTAINER: tube}

    def in_target(self, world) -> bool:
        return screwdriver.handle_up_in_tube(world.object_pose(OBJECT), world.object_pose(CONTAINER))

    def plan(self, world) -> list[Phase]:
        return screwdriver.handle_up_plan(world, OBJECT, CONTAINER)


BALL_RADIUS, BALL_MASS = 0.0335, 0.058
MUG_OUTER, MUG_INNER, MUG_HEIGHT, MUG_MASS = 0.049, 0.043, 0.095, 0.3
APPLE_RADIUS, APPLE_MASS = 0.036, 0.15
BASKET_X, BASKET_Y, BASKET_HEIGHT, BASKET_WALL, BASKET_MASS = 0.20, 0.15, 0.07, 0.008, 0.3
TAPE_OUTER, TAPE_INNER, TAPE_HEIGHT, TAPE_MASS = 0.035, 0.022, 0.03, 0.06
TAPE_BOX, TAPE_BOX_HEIGHT, TAPE_BOX_WALL, TAPE_BOX_MASS = 0.15, 0.06, 0.008, 0.25
TILTED_GRASP_DEG = 60.0  # a round object is taken from above and in front, the way a person reaches


def _half_diagonal(x: float, y: float, wall: float) -> float:
    return float(np.hypot(x / 2 + wall, y / 2 + wall))


VARIANTS: dict[str, DropIn | HandleUp] = {
    "ball_mug": DropIn(
        "yellow tennis ball", "white mug",
        lambda c: household.ball(c, BALL_RADIUS, BALL_MASS, (0.8, 0.9, 0.2, 1)),
        lambda c: shapes.hollow_cylinder(c, MUG_OUTER, MUG_INNER, MUG_HEIGHT, MUG_MASS, (0.92, 0.92, 0.9, 1)),
        object_rest_z=BALL_RADIUS, object_radius=BALL_RADIUS, object_footprint=0.05,
        container_footprint=MUG_OUTER + 0.03, container_tall=True, container_yaw_deg=0.0,
        opening=RoundOpening(MUG_INNER), rim_height=MUG_HEIGHT, pitch_deg=TILTED_GRASP_DEG,
        grasp_tolerance_m=0.006),
    "apple_basket": DropIn(
        "red apple", "brown basket",
        lambda c: household.apple(c, APPLE_RADIUS, APPLE_MASS, (0.75, 0.1, 0.1, 1)),
        lambda c: household.open_box(c, BASKET_X, BASKET_Y, BASKET_HEIGHT, BASKET_WALL, BASKET_MASS,
                                     (0.45, 0.3, 0.15, 1)),
        object_rest_z=APPLE_RADIUS + 0.003, object_radius=APPLE_RADIUS, object_footprint=0.05,
        container_footprint=_half_diagonal(BASKET_X, BASKET_Y, BASKET_WALL), container_tall=False,
        container_yaw_deg=45.0, opening=RectOpening(BASKET_X / 2, BASKET_Y / 2), rim_height=BASKET_HEIGHT,
        pitch_deg=TILTED_GRASP_DEG, grasp_tolerance_m=0.005),
    "tape_box": DropIn(
        "blue roll of tape", "cardboard box",
        lambda c: household.tape_roll(c, TAPE_OUTER, TAPE_INNER, TAPE_HEIGHT, TAPE_MASS, (0.2, 0.5, 0.9, 1)),
        lambda c: household.open_box(c, TAPE_BOX, TAPE_BOX, TAPE_BOX_HEIGHT, TAPE_BOX_WALL, TAPE_BOX_MASS,
                                     (0.7, 0.55, 0.35, 1)),
        object_rest_z=TAPE_HEIGHT / 2, object_radius=TAPE_HEIGHT / 2, object_footprint=0.05,
        container_footprint=_half_diagonal(TAPE_BOX, TAPE_BOX, TAPE_BOX_WALL), container_tall=False,
        container_yaw_deg=45.0, opening=RectOpening(TAPE_BOX / 2, TAPE_BOX / 2), rim_height=TAPE_BOX_HEIGHT,
        # thin: only a gripper pointing straight down gets its fingertips either side of it
        pitch_deg=90.0, grasp_tolerance_m=0.005),
    "screwdriver_cylinder": HandleUp(),
}


@TASKS.register("pick_place")
class PickPlace(Task):
    """An object and a container (``objects=``: ball_mug, apple_basket, tape_box, screwdriver_cylinder).

    Parameters
    ----------
    objects : {"ball_mug", "apple_basket", "tape_box", "screwdriver_cylinder"}
        The object variant; its two objects are named ``object`` and ``container`` in every variant.

    Notes
    -----
    Success: the object rests in the container (its centre over the inner floor, below the rim;
    for the screwdriver: the shaft tip in the bore, within 35 deg of handle up), the container
    stands and the gripper has let go.
    """

    name = "pick_place"
    view = GuiView(distance_m=0.95, target=(0.48, 0.0, 0.06))
    movable = (OBJECT,)
    anchors = (OBJECT, CONTAINER)
    upright = (CONTAINER,)
    prompts = {OBJECT: "the object to put away (objects= chooses it)",
               CONTAINER: "the container it goes into"}

    def __init__(self, objects: ObjectsName = DEFAULT_OBJECTS, **kwargs) -> None:
        if objects not in VARIANTS:
            raise ValueError(f"objects {objects!r}: expected one of {', '.join(VARIANTS)}")
        super().__init__(**kwargs)
        self.objects = objects
        self.variant = VARIANTS[objects]
        self.prompts = {OBJECT: self.variant.object_prompt, CONTAINER: self.variant.container_prompt}

    def _create(self, client: int) -> dict[str, int]:
        return self.variant.create(client)

    def _layout(self, rng: np.random.Generator, region: Region) -> dict[str, tuple]:
        return self.variant.layout(rng, region)

    def in_target(self, obj: str) -> bool:
        return self.variant.in_target(self.world)

    def status_success(self) -> bool:
        return (self.world.grasped_object() is None and self.in_target(OBJECT)
                and tilt_deg(self.pose(CONTAINER)[1]) < UPRIGHT_DEG)

    def plan(self) -> list[Phase]:
        if self.status_success():
            return []
        return self.variant.plan(self.world)
