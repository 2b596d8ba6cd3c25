"""Pouring: grasp a bottle of water, orient it towards a red cup and turn it fully upside down.

The water is a batch of small spheres (:mod:`hitl_study.sim.particles`). Success, spills and the
chosen numbers are described in docs/stage2_tasks.md ("Pour").
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import Field

from hitl_study.registry import TASKS
from hitl_study.sim import quaternions as Q
from hitl_study.sim import shapes
from hitl_study.sim.particles import OFF_TABLE_Z, ParticleSpec, Volume, inside
from hitl_study.sim.tasks.base import Region, held_grasp, sample_separated, tilt_deg
from hitl_study.sim.tasks.particle_task import ParticleTask
from hitl_study.types import Phase
from hitl_study.view import GuiView

BOTTLE_OUTER, BOTTLE_INNER, BOTTLE_HEIGHT = 0.030, 0.025, 0.16
BOTTLE_MASS = 0.12
CUP_OUTER, CUP_INNER, CUP_HEIGHT = 0.062, 0.056, 0.09
CUP_MASS = 0.35
GRASP_HEIGHT = 0.11  # tool centre point above the bottle's bottom: near the mouth, a short lever
# slippery, and with some rolling resistance so a drop on the table comes to rest (a puddle) instead
# of rolling away for ever
WATER = ParticleSpec(radius=0.0075, mass=0.004, rgba=(0.25, 0.5, 0.95, 1.0), friction=0.05,
                     rolling_friction=0.02)
WATER_COUNT = 12  # chosen by measurement: docs/stage2_tasks.md, "Particles"
BOTTLE_VOLUME = Volume(bottom=0.0, top=BOTTLE_HEIGHT + 0.005, radius=BOTTLE_INNER)
CUP_VOLUME = Volume(bottom=0.0, top=CUP_HEIGHT + WATER.radius, radius=CUP_INNER)
TILT_DEG = 45.0  # first pose over the cup: leaning towards it, the water not yet running
INVERTED_DEG = 160.0  # "fully inverted": the bottle's axis within 20 deg of straight down
HOVER = 0.06  # above the bottle's top before the hand goes down around it
UP = np.array([0.0, 0.0, 1.0])
CUP_TURN_SHARE = 0.5  # share of the turn to radially-out-at-the-cup the tool makes (see Pour._at_cup)
# The side grasp points the tool horizontally away from the base: closer than ~0.47 m the Gen3's
# fourth joint reaches its limit before the tool does (measured: docs/stage2_tasks.md), so the pour's
# regions start further out than the stage-1 ones. OOD: a 5-6 cm border around ID, still reachable.
POUR_ID_LO, POUR_ID_HI = (0.50, -0.22), (0.62, 0.22)
POUR_REGIONS = {
    "id": Region(POUR_ID_LO, POUR_ID_HI),
    "ood": Region((0.45, -0.28), (0.68, 0.28), POUR_ID_LO, POUR_ID_HI),
}


def side_grasp_quaternion(pointing_xy) -> np.ndarray:
    """Tool pointing horizontally along ``pointing_xy``, its x axis up, fingers closing sideways.

    Returns
    -------
    ndarray, shape (4,)
        xyzw quaternion whose matrix has columns (up, pointing x up, pointing).
    """
    u = np.array([pointing_xy[0], pointing_xy[1], 0.0])
    u /= np.linalg.norm(u)
    m = np.column_stack([UP, np.cross(u, UP), u])
    return Q.normalized(Q.from_rotation_matrix(m))


def rolled(tool: np.ndarray, angle_rad: float) -> np.ndarray:
    """``tool`` turned about its own z (pointing) axis: the wrist's last joint turning."""
    return Q.compose(tool, Q.from_rotvec(np.array([0.0, 0.0, angle_rad])))


@TASKS.register("pour")
class Pour(ParticleTask):
    """A 16 cm bottle holding water and a 9 cm red cup.

    Parameters
    ----------
    enough_fraction : float
        Share of the water that must be in the cup for success (our reading of "poured").
    spill_limit : int
        Most particles that may come to rest outside bottle and cup; one more is a required reset
        ("spilled").
    particle_count : int
        Spheres of water in the bottle.

    Notes
    -----
    Success: the bottle was turned at least ``INVERTED_DEG`` from upright at some moment, at least
    ``enough_fraction`` of the water lies in the cup, no particle is still falling outside the
    containers, and at most ``spill_limit`` particles spilled.
    """

    name = "pour"
    view = GuiView(distance_m=0.9, target=(0.47, 0.0, 0.12))
    movable = ("bottle",)
    anchors = ("bottle", "red cup")
    upright = ("bottle", "red cup")
    regions = POUR_REGIONS
    prompts = {"bottle": "plastic bottle", "red cup": "red cup"}
    particle_spec = WATER
    particle_key, particle_prompt = "water", "water in the bottle (blue spheres)"
    source, source_radius_m = "bottle", BOTTLE_INNER * 0.9

    def __init__(self, reset_on_drop: bool = True,
                 stuck_after_s: Annotated[float, Field(gt=0, le=600)] = 2.0,
                 enough_fraction: Annotated[float, Field(gt=0, le=1)] = 0.6,
                 spill_limit: Annotated[int, Field(ge=0)] = 3,
                 particle_count: Annotated[int, Field(ge=1, le=200)] = WATER_COUNT) -> None:
        super().__init__(reset_on_drop, stuck_after_s, enough_fraction, spill_limit,
                         particle_count)
        self.inverted_seen = False
        self._held: tuple | None = None
        self._counts = {"bottle": 0, "cup": 0, "loose_moving": 0}

    # --------------------------------------------------------------- building
    def _create(self, client: int) -> dict[str, int]:
        self._create_particles(client)
        return {
            "bottle": shapes.hollow_cylinder(client, BOTTLE_OUTER, BOTTLE_INNER, BOTTLE_HEIGHT,
                                             BOTTLE_MASS, (0.8, 0.9, 0.95, 0.6), segments=12),
            "red cup": shapes.hollow_cylinder(client, CUP_OUTER, CUP_INNER, CUP_HEIGHT, CUP_MASS,
                                              (0.85, 0.1, 0.1, 1.0)),
        }

    def _forget(self) -> None:
        self.inverted_seen = False
        self._held = None

    def _layout(self, rng: np.random.Generator, region: Region) -> dict[str, tuple]:
        bottle_xy, cup_xy = sample_separated(rng, region, [BOTTLE_OUTER + 0.03, CUP_OUTER + 0.03],
                                             tall=[True, True])
        return {"bottle": ((*bottle_xy, 0.0), (0, 0, 0, 1)), "red cup": ((*cup_xy, 0.0), (0, 0, 0, 1))}

    # --------------------------------------------------------------- checks
    def observe(self, time_s: float) -> None:
        dt = max(0.0, time_s - self._last_t)
        super().observe(time_s)
        pts, speeds = self.particles.positions(), self.particles.speeds()
        in_bottle = inside(pts, BOTTLE_VOLUME, *self.pose("bottle"))
        in_cup = inside(pts, CUP_VOLUME, *self.pose("red cup"))
        self.spills.update(in_bottle | in_cup, speeds, dt, lost=pts[:, 2] < OFF_TABLE_Z)
        loose = ~in_bottle & ~in_cup & ~self.spills.spilled
        self._counts = {"bottle": int(in_bottle.sum()), "cup": int((in_cup & ~in_bottle).sum()),
                        "loose_moving": int((loose & (speeds >= 0.05)).sum())}
        if tilt_deg(self.pose("bottle")[1]) >= INVERTED_DEG:
            self.inverted_seen = True
        self._latch_grip()

    def counts(self) -> dict[str, int]:
        """Particles in the bottle, in the cup, spilled and still falling, as last observed."""
        return {**self._counts, "spilled": self.spills.n_spilled, "total": self.particle_count}

    def in_target(self, obj: str) -> bool:
        return False  # the bottle has no resting place: put down anywhere it is a dropped bottle

    def status_success(self) -> bool:
        counts = self._counts
        return bool(self.inverted_seen and counts["loose_moving"] == 0
                    and counts["cup"] >= self.enough_fraction * self.particle_count
                    and self.spills.n_spilled <= self.spill_limit)

    # --------------------------------------------------------------- plan
    def _grip(self) -> tuple[np.ndarray, np.ndarray, float]:
        """The upright tool orientation, the mouth in the tool frame and the turn's sign.

        Latched at the grasp (:meth:`observe`): read back from a tool turned half over, the upright
        orientation would be ambiguous, and the plan would flip between the two ways round.
        """
        if self._held is not None:
            return self._held
        bottle, _ = self.pose("bottle")
        upright = side_grasp_quaternion(bottle[:2])
        anchor = np.array([BOTTLE_HEIGHT - GRASP_HEIGHT, 0.0, 0.0])
        return upright, anchor, self._turn_sign(upright, bottle)

    def _at_cup(self, upright: np.ndarray) -> np.ndarray:
        """The upright tool turned about the vertical, half way to pointing radially out at the cup.

        The bottle turns freely about its own (vertical) axis, so this keeps the grasp. Pointing
        the way it did at the bottle, the tool beside a cup near the base was out of reach (ID
        seeds 2 and 6); turned all the way, a long carry across the front stalled with the sixth
        joint at its limit (OOD seeds 1 and 2). Half way did both (docs/stage2_tasks.md).
        """
        cup, _ = self.pose("red cup")
        pointing = Q.apply(upright, (0.0, 0.0, 1.0))
        turn = np.angle(np.exp(1j * (np.arctan2(cup[1], cup[0]) - np.arctan2(pointing[1], pointing[0]))))
        return Q.compose(Q.from_yaw(float(CUP_TURN_SHARE * turn)), upright)

    def _turn_sign(self, upright: np.ndarray, bottle: np.ndarray) -> float:
        # turn the mouth towards the cup from the side the bottle is on (the shorter carry)
        side = Q.apply(self._at_cup(upright), (0.0, 1.0, 0.0))
        cup, _ = self.pose("red cup")
        return -1.0 if float(np.dot(bottle[:2] - cup[:2], side[:2])) > 0 else 1.0

    def _latch_grip(self) -> None:
        if self.world.grasped_object() != "bottle":
            self._held = None
            return
        if self._held is None:
            tcp, tool = self.world.robot.ee_pose()
            tool = Q.normalized(tool)
            bottle, bottle_q = self.pose("bottle")
            mouth = bottle + Q.apply(Q.normalized(bottle_q), (0.0, 0.0, BOTTLE_HEIGHT))
            upright = Q.compose(Q.align(Q.apply(tool, (1.0, 0.0, 0.0))), tool)
            self._held = (upright, Q.apply(Q.conjugate(tool), mouth - tcp),
                          self._turn_sign(upright, bottle))

    def plan(self) -> list[Phase]:
        if self.status_success():
            return []
        held = self.world.grasped_object() == "bottle"
        upright, anchor, sign = self._grip()
        bottle, _ = self.pose("bottle")
        cup, _ = self.pose("red cup")
        rim = cup[2] + CUP_HEIGHT
        at_cup = self._at_cup(upright)
        side = Q.apply(at_cup, (0.0, 1.0, 0.0))
        tilted = rolled(at_cup, sign * np.radians(TILT_DEG))
        inverted = rolled(at_cup, sign * np.pi)
        # the mouth is what a person watches while pouring: held over the cup's centre while the
        # bottle turns from leaning towards the cup to upside down
        tilt_mouth = np.array([cup[0], cup[1], rim + 0.10])  # the gripper above the rim
        pour_mouth = np.array([cup[0], cup[1], rim + 0.05])
        tilt_tcp = tilt_mouth - Q.apply(tilted, anchor)
        pour_tcp = pour_mouth - Q.apply(inverted, anchor)
        watched = {"anchor": anchor}
        pour = Phase("pour", "bottle", pour_tcp, inverted, None, 0.015, 8.0, **watched)
        if held and self.inverted_seen:
            return [pour]  # hold it upside down over the cup until the water has run out
        phases: list[Phase] = []
        grasp = bottle + [0.0, 0.0, GRASP_HEIGHT]
        if not held:
            # from straight above: the open fingers pass either side of the bottle, the palm's
            # face stays 1 cm off it (a sideways approach from afar would sweep it over)
            phases += [
                Phase("approach", "bottle", bottle + [0.0, 0.0, BOTTLE_HEIGHT + HOVER], upright,
                      "open", 0.01, 8.0),
                Phase("grasp", "bottle", grasp, upright, "close", 0.008, 8.0),
            ]
        # upright beside the cup, clear of it (turning, the bottle's bottom swings away from it)
        beside = cup[:2] - sign * side[:2] / max(np.linalg.norm(side[:2]), 1e-9) * (
            CUP_OUTER + BOTTLE_OUTER + 0.02)
        carry = np.array([beside[0], beside[1], rim + GRASP_HEIGHT + 0.02])
        tcp, tool = self.world.robot.ee_pose()
        if not held or tcp[2] < rim + 0.02:
            if held:  # the grasp, done: kept so that the lift comes next (see held_grasp)
                phases.append(held_grasp("bottle", tcp, tool))
            start = grasp if not held else tcp
            phases.append(Phase("lift", "bottle", np.array([start[0], start[1], carry[2]]),
                                upright, None, 0.02, 10.0))
        phases += [
            Phase("transport", "bottle", carry, at_cup, None, 0.015, 8.0),
            Phase("orient", "bottle", tilt_tcp, tilted, None, 0.015, 8.0, **watched),
            pour,
        ]
        return phases
