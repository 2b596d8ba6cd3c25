"""Granular loads (water in a bottle, beans in a pot) as many small rigid spheres.

A :class:`Particles` batch is created in one ``createMultiBody(batchPositions=...)`` call and
tracked as a whole: where each sphere is, how fast it moves, and which container volume holds it.
:class:`SpillTracker` turns those readings into the stage-2 outcome words: a particle *spilled*
once it came to rest outside every container it may be in, and the task counts how many reached
the target. Sizes and counts are chosen by measurement (docs/stage2_tasks.md, "Particles").
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pybullet as p

from hitl_study.sim import quaternions

OFF_TABLE_Z = -0.02  # a centre this far below the table top: the sphere left the table
REST_SPEED = 0.05  # m/s: slower than this a sphere is "at rest" (a falling one passes 0.05 in 5 ms)
SPILL_SETTLE_S = 0.25  # at rest outside every container this long: spilled (a bounce's apex is not)
# spheres as plain rigid bodies rather than one-link multibodies: measured 1.8x faster stepping
# (docs/stage2_tasks.md, "Particles")
MAXIMAL_COORDINATES = True


@dataclass(frozen=True)
class ParticleSpec:
    """What one batch's spheres are made of.

    Attributes
    ----------
    radius : float
        m.
    mass : float
        kg per sphere.
    rgba : tuple of 4 float
    friction, rolling_friction, restitution : float
        Contact parameters (beans: high rolling friction, so a heap stays a heap).
    """

    radius: float
    mass: float
    rgba: tuple[float, float, float, float]
    friction: float = 0.5
    rolling_friction: float = 0.0
    restitution: float = 0.0


class Particles:
    """A batch of identical spheres in one PyBullet client.

    Parameters
    ----------
    client : int
        PyBullet client id.
    spec : ParticleSpec
    count : int
        Number of spheres (created at the origin, below the table, until :meth:`place`).
    """

    def __init__(self, client: int, spec: ParticleSpec, count: int) -> None:
        if count < 1:
            raise ValueError(f"particle count must be >= 1, got {count}")
        self.client, self.spec = client, spec
        col = p.createCollisionShape(p.GEOM_SPHERE, radius=spec.radius, physicsClientId=client)
        vis = p.createVisualShape(p.GEOM_SPHERE, radius=spec.radius, rgbaColor=list(spec.rgba),
                                  physicsClientId=client)
        start = [[0.0, 0.0, -1.0 - 3 * spec.radius * k] for k in range(count)]
        ids = p.createMultiBody(spec.mass, col, vis, batchPositions=start,
                                useMaximalCoordinates=MAXIMAL_COORDINATES,
                                physicsClientId=client)
        self.ids = [ids] if isinstance(ids, int) else list(ids)
        for body in self.ids:
            # resting spheres sleep (no solver work) until the container moves them again
            p.changeDynamics(body, -1, lateralFriction=spec.friction,
                             rollingFriction=spec.rolling_friction, spinningFriction=0.001,
                             restitution=spec.restitution,
                             activationState=p.ACTIVATION_STATE_ENABLE_SLEEPING,
                             physicsClientId=client)

    def __len__(self) -> int:
        return len(self.ids)

    def place(self, positions: np.ndarray) -> None:
        """Teleport the spheres to ``positions`` (N, 3), velocities zeroed."""
        for body, pos in zip(self.ids, np.asarray(positions, dtype=float)):
            p.resetBasePositionAndOrientation(body, pos.tolist(), [0, 0, 0, 1], physicsClientId=self.client)
            p.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0], physicsClientId=self.client)

    def positions(self) -> np.ndarray:
        """Centres (N, 3), base frame."""
        return np.array([p.getBasePositionAndOrientation(b, physicsClientId=self.client)[0]
                         for b in self.ids])

    def speeds(self) -> np.ndarray:
        """Linear speeds (N,), m/s."""
        return np.array([np.linalg.norm(p.getBaseVelocity(b, physicsClientId=self.client)[0])
                         for b in self.ids])


@dataclass(frozen=True)
class Volume:
    """The inside of a container in its body frame: an upright cylinder or a box.

    Attributes
    ----------
    radius : float or None
        Cylinder radius (m); None for a box.
    half_xy : tuple of 2 float or None
        Box half extents in x and y (m); None for a cylinder.
    bottom, top : float
        Height range in the body frame (m).
    centre_xy : tuple of 2 float
        Axis of the cylinder / centre of the box in the body frame.
    """

    bottom: float
    top: float
    radius: float | None = None
    half_xy: tuple[float, float] | None = None
    centre_xy: tuple[float, float] = (0.0, 0.0)

    def contains(self, local: np.ndarray) -> np.ndarray:
        """Mask (N,) of the body-frame points (N, 3) inside the volume."""
        d = local[:, :2] - np.asarray(self.centre_xy)
        if self.radius is not None:
            across = np.hypot(d[:, 0], d[:, 1]) <= self.radius
        else:
            across = np.all(np.abs(d) <= np.asarray(self.half_xy), axis=1)
        return across & (local[:, 2] >= self.bottom) & (local[:, 2] <= self.top)


def inside(points: np.ndarray, volume: Volume, position, quaternion) -> np.ndarray:
    """Mask (N,) of base-frame ``points`` inside ``volume`` of a body at ``position``, ``quaternion``."""
    rot = quaternions.to_matrix(np.asarray(quaternion, dtype=float))
    local = (np.asarray(points) - np.asarray(position)) @ rot  # R^T (x - t), row-wise
    return volume.contains(local)


def packed_in_cylinder(count: int, particle_radius: float, radius: float, floor_z: float,
                       centre_xy, rng: np.random.Generator | None = None) -> np.ndarray:
    """``count`` sphere centres in layers on a floor inside a cylinder, lowest layer first.

    Spheres sit on a square grid of pitch ``2.1 r`` clipped to the cylinder, one layer above the
    other; ``rng`` jitters them sideways by up to 3 % of a radius per axis, so a heap is not a
    crystal (at most 0.085 r closer: no two start inside each other).

    Returns
    -------
    ndarray, shape (count, 3)
    """
    pitch = 2.1 * particle_radius
    reach = radius - particle_radius * 1.05
    steps = np.arange(-reach, reach + 1e-9, pitch)
    grid = np.array([(x, y) for x in steps for y in steps if np.hypot(x, y) <= reach])
    if len(grid) == 0:
        raise ValueError("container narrower than one particle")
    out = []
    layer = 0
    while len(out) < count:
        z = floor_z + particle_radius * 1.02 + layer * pitch
        for xy in grid[: count - len(out)]:
            out.append((xy[0], xy[1], z))
        layer += 1
    pts = np.array(out)
    pts[:, :2] += np.asarray(centre_xy, dtype=float)
    if rng is not None:
        pts[:, :2] += rng.uniform(-0.03, 0.03, (len(pts), 2)) * particle_radius
    return pts


@dataclass
class SpillTracker:
    """Which particles spilled: at rest for :data:`SPILL_SETTLE_S` outside every allowed volume.

    A spilled particle stays spilled (water on the table is not poured any more), even if it is
    knocked back into a container later.

    Attributes
    ----------
    spilled : ndarray of bool, shape (N,)
    rest_s : ndarray, shape (N,)
        How long each particle has lain still outside the containers, s.
    """

    count: int
    spilled: np.ndarray = field(init=False)
    rest_s: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """Nothing spilled."""
        self.spilled = np.zeros(self.count, dtype=bool)
        self.rest_s = np.zeros(self.count)

    def update(self, contained: np.ndarray, speeds: np.ndarray, dt: float,
               lost: np.ndarray | None = None) -> None:
        """One observation: ``contained`` (N,) inside some allowed volume, ``speeds`` (N,) m/s.

        ``lost`` (N,) marks particles that left the table (below its top): spilled at once, since
        a sphere falling past the table's edge never comes to rest.
        """
        loose = ~np.asarray(contained) & (np.asarray(speeds) < REST_SPEED)
        self.rest_s = np.where(loose, self.rest_s + dt, 0.0)
        self.spilled |= self.rest_s >= SPILL_SETTLE_S
        if lost is not None:
            self.spilled |= np.asarray(lost, dtype=bool)

    @property
    def n_spilled(self) -> int:
        """Number of spilled particles."""
        return int(self.spilled.sum())
