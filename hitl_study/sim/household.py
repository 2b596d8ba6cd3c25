"""Stage-2 household objects built from primitives: cans, a tennis ball, an apple, a tape roll and
open boxes (a cardboard box, a basket). Real sizes (metres) and masses (kg); nothing is downloaded.

Each is one rigid body made by :func:`hitl_study.sim.shapes.compound`, so it has one id to segment
and track. Round objects that lie or sit on the table are given flats (a can is a 12-sided prism,
the apple a flat underside) or rolling resistance (the felt tennis ball): a true cylinder or
sphere rolls away from the lightest touch of a finger, which real cans (their rims) and apples do not.
"""

from __future__ import annotations

import numpy as np
import pybullet as p

from hitl_study.sim.shapes import Part, compound, tube_wall_parts

CAN_SIDES = 12  # a prism of this many faces stands in for the can's round wall
BALL_ROLLING_FRICTION = 0.002  # felt on wood: a nudged ball rolls a few centimetres, not off the table


def polygon_prism_parts(radius: float, length: float, sides: int = CAN_SIDES) -> list[Part]:
    """A regular ``sides``-gon prism along z, centred on the origin, from ``sides / 2`` crossed boxes.

    Each box spans one pair of opposite faces (half extents: apothem, half a side, half the length);
    their union is the prism exactly, since every point of the polygon lies within the box of the
    face pair it is nearest to. One face pair is normal to the local x axis.
    """
    if sides % 2 or sides < 4:
        raise ValueError(f"a prism of crossed boxes needs an even number of sides >= 4, got {sides}")
    apothem = radius * np.cos(np.pi / sides)
    half_side = radius * np.sin(np.pi / sides)
    parts = []
    for k in range(sides // 2):
        quat = tuple(p.getQuaternionFromEuler([0.0, 0.0, 2 * np.pi * k / sides]))
        parts.append(Part("box", (apothem, half_side, length / 2), quaternion=quat))
    return parts


def can(client: int, radius: float, length: float, mass: float, rgba) -> int:
    """A drinks can: a 12-sided prism along its local z axis, origin at its centre."""
    return compound(client, polygon_prism_parts(radius, length), mass, rgba)


def ball(client: int, radius: float, mass: float, rgba) -> int:
    """A felt ball (tennis ball) with rolling resistance, origin at its centre."""
    body = compound(client, [Part("sphere", (radius,))], mass, rgba)
    p.changeDynamics(body, -1, rollingFriction=BALL_ROLLING_FRICTION, spinningFriction=0.002,
                     physicsClientId=client)
    return body


def apple(client: int, radius: float, mass: float, rgba) -> int:
    """A round apple on a flat underside (a thin pad 3 mm below the sphere), origin at its centre.

    The pad, 3 cm across, makes it sit like a real apple on its base; the centre is
    ``radius + 0.003`` above the table at rest.
    """
    pad = Part("box", (0.015, 0.015, 0.002), (0.0, 0.0, -radius - 0.001))
    return compound(client, [Part("sphere", (radius,)), pad], mass, rgba)


def tape_roll(client: int, outer_radius: float, inner_radius: float, height: float, mass: float,
              rgba, segments: int = 12) -> int:
    """A roll of tape lying flat, origin at its centre: a ring to the camera, a solid prism to the physics.

    Nothing touches the hole. With the ring's 12 wall boxes as collision shapes, a physics step
    while the fingers closed on it took 1.3 ms against 0.45 ms for the tennis ball (one
    measurement on the shared machine); with the 8-sided prism of 4 boxes, 0.43 ms.
    """
    ring = tube_wall_parts(outer_radius, inner_radius, -height / 2, height, segments)
    solid = polygon_prism_parts(outer_radius, height, sides=8)
    return compound(client, solid, mass, rgba, visual_parts=ring)


def open_box(client: int, inner_x: float, inner_y: float, height: float, wall: float, mass: float,
             rgba) -> int:
    """An open-topped box: a floor and four walls standing on it; origin at the bottom centre.

    ``inner_x`` x ``inner_y`` is the free floor inside the walls; the walls reach ``height``.
    """
    hx, hy = inner_x / 2 + wall, inner_y / 2 + wall
    wall_h = height - wall
    parts = [Part("box", (hx, hy, wall / 2), (0.0, 0.0, wall / 2))]
    for sx, sy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        half = (wall / 2, hy, wall_h / 2) if sx else (hx, wall / 2, wall_h / 2)
        parts.append(Part("box", half, (sx * (hx - wall / 2), sy * (hy - wall / 2), wall + wall_h / 2)))
    return compound(client, parts, mass, rgba, inertial_offset=(0.0, 0.0, height * 0.3))
