"""Scooping beans: a spoon made to be held by the gripper takes beans from a green pot to a white bowl.

The beans are small spheres (:mod:`hitl_study.sim.particles`). Success, spills and the chosen
numbers are described in docs/stage2_tasks.md ("Scoop").
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import Field

from hitl_study.registry import TASKS
from hitl_study.sim import quaternions as Q
from hitl_study.sim import shapes
from hitl_study.sim.particles import OFF_TABLE_Z, ParticleSpec, Volume, inside
from hitl_study.sim.shapes import Part
from hitl_study.sim.tasks.base import Region, down_quaternion, held_grasp, sample_separated
from hitl_study.sim.tasks.particle_task import FLOOR, ParticleTask
from hitl_study.types import Phase
from hitl_study.view import GuiView

# the spoon, body frame: origin at the handle's centre (where it is held), the scoop along +x.
# "Modified" so a gripper can use it in a pot: the scoop hangs DROP below the handle on a neck (a
# flat spoon levelled at a pot's bottom would put the hand inside the pot's wall), and a foot under
# the handle's end keeps it lying level on the table, handle up, ready to be taken from above.
HANDLE_HALF = (0.06, 0.011, 0.008)
DROP = 0.065  # the handle clears the pot's 5 cm rim with the scoop on its floor
SCOOP_LENGTH, SCOOP_WIDTH, SCOOP_WALL = 0.06, 0.056, 0.025  # open at the front (+x) and the top
NECK_X = HANDLE_HALF[0] + 0.004
SCOOP_CENTRE = np.array([NECK_X + 0.004 + SCOOP_LENGTH / 2, 0.0, -HANDLE_HALF[2] - DROP + 0.004])
SPOON_MASS = 0.1
POT_OUTER, POT_INNER, POT_HEIGHT = 0.066, 0.060, 0.05
POT_MASS = 3.0  # cast iron: the spoon's push along the bottom does not slide it
BOWL_OUTER, BOWL_INNER, BOWL_HEIGHT = 0.075, 0.069, 0.045
BOWL_MASS = 0.5
BEANS = ParticleSpec(radius=0.007, mass=0.002, rgba=(0.55, 0.3, 0.15, 1.0), friction=0.6,
                     rolling_friction=0.01)
BEAN_COUNT = 30  # chosen by measurement: docs/stage2_tasks.md, "Particles"
POT_VOLUME = Volume(bottom=0.0, top=POT_HEIGHT + BEANS.radius, radius=POT_INNER)
BOWL_VOLUME = Volume(bottom=0.0, top=BOWL_HEIGHT + BEANS.radius, radius=BOWL_INNER)
SCOOP_VOLUME = Volume(bottom=float(SCOOP_CENTRE[2]) - 0.002, top=float(SCOOP_CENTRE[2]) + 0.03,
                      half_xy=(SCOOP_LENGTH / 2 + 0.004, SCOOP_WIDTH / 2),
                      centre_xy=(float(SCOOP_CENTRE[0]), 0.0))
DIG_DEG = 15.0  # the scoop's tip down going into the beans
CARRY_DEG = 12.0  # tip up while carrying: the beans roll back against the scoop's back wall
TIP_DEG = 75.0  # tip down over the bowl: the beans slide out over the open front
HOVER = 0.10  # above the handle: the hand comes down clear of the pot's rim
GRASP_LIFT = 0.005  # the tool centre point above the handle's centre: the fingertips clear the table
SPOON_SPREAD_DEG = 60.0  # the scoop points away from the robot within this of radially


def spoon_parts() -> list[Part]:
    """Handle, foot, neck, scoop floor and two side walls (the scoop's front is open)."""
    hx, hy, hz = HANDLE_HALF
    cx, bottom = float(SCOOP_CENTRE[0]), -hz - DROP
    half_l, half_w = SCOOP_LENGTH / 2, SCOOP_WIDTH / 2
    wall_z = bottom + 0.004 + SCOOP_WALL / 2
    neck_half_h = (DROP + 2 * hz) / 2
    return [
        Part("box", (hx, hy, hz)),
        Part("box", (0.008, hy, DROP / 2), (-hx + 0.008, 0.0, -hz - DROP / 2)),  # foot
        Part("box", (0.004, half_w, neck_half_h), (NECK_X, 0.0, hz - neck_half_h)),  # neck
        Part("box", (half_l, half_w, 0.002), (cx, 0.0, bottom + 0.002)),  # floor
        Part("box", (half_l, 0.002, SCOOP_WALL / 2), (cx, half_w - 0.002, wall_z)),
        Part("box", (half_l, 0.002, SCOOP_WALL / 2), (cx, -half_w + 0.002, wall_z)),
    ]


def pitched(tool: np.ndarray, tip_down_deg: float) -> np.ndarray:
    """A top-down ``tool`` turned about its y axis so the spoon's tip (tool +x) goes down."""
    return Q.compose(tool, Q.from_rotvec(np.array([0.0, -np.radians(tip_down_deg), 0.0])))


@TASKS.register("scoop")
class Scoop(ParticleTask):
    """A 24 cm spoon lying on the table, a green pot of beans and a white bowl.

    Parameters
    ----------
    enough_fraction : float
        Share of the scooped load (beans on the spoon as it left the pot) that must reach the bowl.
    min_load : int
        Fewest beans a scoop must lift out of the pot to count ("a moderate scoop").
    spill_limit : int
        Most beans that may come to rest outside pot, spoon and bowl; one more is a required
        reset ("spilled").
    particle_count : int
        Beans in the pot.
    """

    name = "scoop"
    view = GuiView(distance_m=0.9, target=(0.47, 0.0, 0.06))
    movable = ("spoon",)
    anchors = ("spoon", "green pot", "white bowl")
    upright = ("green pot", "white bowl")
    prompts = {"spoon": "spoon with a square scoop", "green pot": "green pot",
               "white bowl": "white bowl"}
    particle_spec = BEANS
    particle_key, particle_prompt = "beans", "beans (brown spheres)"
    source, source_radius_m = "green pot", POT_INNER * 0.95

    def __init__(self, reset_on_drop: bool = True,
                 stuck_after_s: Annotated[float, Field(gt=0, le=600)] = 2.0,
                 enough_fraction: Annotated[float, Field(gt=0, le=1)] = 0.6,
                 min_load: Annotated[int, Field(ge=1)] = 3,
                 spill_limit: Annotated[int, Field(ge=0)] = 2,
                 particle_count: Annotated[int, Field(ge=1, le=200)] = BEAN_COUNT) -> None:
        super().__init__(reset_on_drop, stuck_after_s, enough_fraction, spill_limit,
                         particle_count)
        self.min_load = min_load
        self._forget()

    def _forget(self) -> None:
        self.dug = False  # the scoop went down into the beans
        self.load = 0  # beans on the scoop as it last came up out of the pot
        self.tipped = False  # tipped over the bowl with a load
        self._held: tuple | None = None
        self._counts = {"pot": self.particle_count, "spoon": 0, "bowl": 0, "loose_moving": 0}

    # --------------------------------------------------------------- building
    def _create(self, client: int) -> dict[str, int]:
        self._create_particles(client)
        return {
            "spoon": shapes.compound(client, spoon_parts(), SPOON_MASS, (0.75, 0.75, 0.78, 1.0),
                                     inertial_offset=(0.03, 0.0, -0.02)),
            "green pot": shapes.hollow_cylinder(client, POT_OUTER, POT_INNER, POT_HEIGHT, POT_MASS,
                                                (0.2, 0.6, 0.25, 1.0)),
            "white bowl": shapes.hollow_cylinder(client, BOWL_OUTER, BOWL_INNER, BOWL_HEIGHT,
                                                 BOWL_MASS, (0.95, 0.95, 0.93, 1.0)),
        }

    def _layout(self, rng: np.random.Generator, region: Region) -> dict[str, tuple]:
        spoon_xy, pot_xy, bowl_xy = sample_separated(
            rng, region, [0.10, POT_OUTER + 0.03, BOWL_OUTER + 0.03], tall=[False, True, False])
        yaw = np.arctan2(spoon_xy[1], spoon_xy[0]) + rng.uniform(-1, 1) * np.radians(SPOON_SPREAD_DEG)
        return {
            "spoon": ((*spoon_xy, HANDLE_HALF[2] + DROP), tuple(Q.from_yaw(yaw))),
            "green pot": ((*pot_xy, 0.0), (0, 0, 0, 1)),
            "white bowl": ((*bowl_xy, 0.0), (0, 0, 0, 1)),
        }

    # --------------------------------------------------------------- checks
    def scoop_centre(self) -> np.ndarray:
        """Centre of the scoop's floor, base frame."""
        pos, quat = self.pose("spoon")
        return pos + Q.apply(Q.normalized(quat), SCOOP_CENTRE)

    def observe(self, time_s: float) -> None:
        dt = max(0.0, time_s - self._last_t)
        super().observe(time_s)
        pts, speeds = self.particles.positions(), self.particles.speeds()
        in_pot = inside(pts, POT_VOLUME, *self.pose("green pot"))
        in_bowl = inside(pts, BOWL_VOLUME, *self.pose("white bowl"))
        on_spoon = inside(pts, SCOOP_VOLUME, *self.pose("spoon"))
        self.spills.update(in_pot | in_bowl | on_spoon, speeds, dt, lost=pts[:, 2] < OFF_TABLE_Z)
        loose = ~(in_pot | in_bowl | on_spoon | self.spills.spilled)
        self._counts = {"pot": int((in_pot & ~on_spoon).sum()), "spoon": int(on_spoon.sum()),
                        "bowl": int((in_bowl & ~on_spoon).sum()),
                        "loose_moving": int((loose & (speeds >= 0.05)).sum())}
        self._update_stage()

    def _update_stage(self) -> None:
        held = self.world.grasped_object() == "spoon"
        if not held:
            self._held, self.dug = None, False
            return
        self._latch_grip()
        centre = self.scoop_centre()
        pot, _ = self.pose("green pot")
        over_pot = np.hypot(*(centre[:2] - pot[:2])) < POT_INNER
        if over_pot and centre[2] < pot[2] + FLOOR + 0.025:
            self.dug = True
        if self.dug and centre[2] > pot[2] + POT_HEIGHT + 0.02:
            self.dug = False
            self.load = self._counts["spoon"]
        bowl, _ = self.pose("white bowl")
        over_bowl = np.hypot(*(centre[:2] - bowl[:2])) < BOWL_INNER
        tool_x = Q.apply(Q.normalized(self.world.robot.ee_pose()[1]), (1.0, 0.0, 0.0))
        if over_bowl and self.load and tool_x[2] < -np.sin(np.radians(TIP_DEG - 15.0)):
            self.tipped = True

    def _latch_grip(self) -> None:
        if self._held is None:
            tcp, tool = self.world.robot.ee_pose()
            tool = Q.normalized(tool)
            # level: the tool straight down with its x along the spoon's heading
            heading = Q.apply(tool, (1.0, 0.0, 0.0))
            level = down_quaternion(float(np.arctan2(heading[1], heading[0])))
            self._held = (level, Q.apply(Q.conjugate(tool), self.scoop_centre() - tcp))

    def counts(self) -> dict[str, int]:
        """Beans in the pot, on the spoon, in the bowl, spilled, still falling, and the load."""
        return {**self._counts, "spilled": self.spills.n_spilled, "load": self.load,
                "total": self.particle_count}

    def in_target(self, obj: str) -> bool:
        return False  # the spoon is not put down in the task: a dropped spoon is a reset

    def status_success(self) -> bool:
        counts = self._counts
        return bool(self.load >= self.min_load and counts["loose_moving"] == 0
                    and counts["bowl"] >= self.enough_fraction * self.load
                    and self.spills.n_spilled <= self.spill_limit)

    # --------------------------------------------------------------- plan
    def _grip(self) -> tuple[np.ndarray, np.ndarray]:
        """The level tool orientation and the scoop's centre in the tool frame (latched at the grasp)."""
        if self._held is not None:
            return self._held
        _, quat = self.pose("spoon")
        heading = Q.apply(Q.normalized(quat), (1.0, 0.0, 0.0))
        level = down_quaternion(float(np.arctan2(heading[1], heading[0])))
        return level, Q.apply(Q.conjugate(level),
                              Q.apply(Q.normalized(quat), SCOOP_CENTRE) - [0.0, 0.0, GRASP_LIFT])

    def plan(self) -> list[Phase]:
        if self.status_success():
            return []
        level, anchor = self._grip()
        held = self.world.grasped_object() == "spoon"
        spoon, _ = self.pose("spoon")
        pot, _ = self.pose("green pot")
        bowl, _ = self.pose("white bowl")
        heading = Q.apply(level, (1.0, 0.0, 0.0))
        watched = {"anchor": anchor}

        def at(centre, tool) -> np.ndarray:  # the tool centre point that puts the scoop at ``centre``
            return np.asarray(centre, dtype=float) - Q.apply(tool, anchor)

        carry, tip = pitched(level, -CARRY_DEG), pitched(level, TIP_DEG)
        bowl_top = bowl[2] + BOWL_HEIGHT
        tip_phase = Phase("pour", "spoon", at(bowl[:2].tolist() + [bowl_top + 0.035], tip), tip,
                          None, 0.02, 8.0, **watched)
        to_bowl = Phase("transport", "spoon", at(bowl[:2].tolist() + [bowl_top + 0.06], carry),
                        carry, None, 0.015, 8.0, **watched)
        if held and self.tipped:
            return [tip_phase]
        if held and self.load >= self.min_load and not self.dug:
            return [to_bowl, tip_phase]
        floor = pot[2] + FLOOR
        dig = pitched(level, DIG_DEG)
        tip_on_floor = floor + 0.004 + SCOOP_LENGTH / 2 * np.sin(np.radians(DIG_DEG))
        if held and self.dug:
            # a shovel's push along the bottom, tip down: the beans ahead ride up over the front edge
            # (a scoop levelled on a full layer rides on the beans instead of getting under them)
            ahead = pot + 0.02 * heading
            return [
                Phase("scoop", "spoon", at([ahead[0], ahead[1], tip_on_floor], dig), dig, None,
                      0.012, 8.0, **watched),
                Phase("lift", "spoon", at(pot[:2].tolist() + [pot[2] + POT_HEIGHT + 0.06], carry),
                      carry, None, 0.02, 8.0, **watched),
                to_bowl, tip_phase,
            ]
        behind = pot - 0.01 * heading  # the neck, a scoop behind, clear of the near wall
        phases: list[Phase] = []
        if not held:
            phases += [
                Phase("approach", "spoon", spoon + [0.0, 0.0, HOVER], level, "open", 0.01, 8.0),
                Phase("grasp", "spoon", spoon + [0.0, 0.0, GRASP_LIFT], level, "close", 0.006, 8.0),
            ]
        tcp, tool = self.world.robot.ee_pose()
        if not held or tcp[2] < pot[2] + POT_HEIGHT + 0.03 and np.hypot(*(tcp[:2] - pot[:2])) > 0.12:
            if held:  # the grasp, done: kept so that the lift comes next (see held_grasp)
                phases.append(held_grasp("spoon", tcp, tool))
            start = spoon if not held else tcp
            phases.append(Phase("lift", "spoon", np.array([start[0], start[1], 0.2]), level, None,
                                0.02, 10.0))
        phases += [
            Phase("transport", "spoon", at(pot[:2].tolist() + [pot[2] + POT_HEIGHT + 0.05], dig),
                  dig, None, 0.015, 8.0, **watched),
            # the tip (half a scoop ahead of its centre, tilted down) on the pot's floor
            Phase("insert", "spoon", at([behind[0], behind[1], tip_on_floor + 0.002], dig), dig, None,
                  0.012, 8.0, **watched),
        ]
        return phases
