"""Task objects from primitive and compound shapes, at real sizes (metres) and masses (kg).

Compound objects are one PyBullet base made of several collision and visual shapes
(``createCollisionShapeArray``), so each is a single rigid body with one id to segment and track.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as p


# createVisualShapeArray crashes PyBullet 3.2.7 beyond 16 shapes
MAX_PARTS = 16


@dataclass(frozen=True)
class Part:
    """One primitive of a compound: ``kind`` "box" (half extents), "cylinder" (radius, height) or
    "sphere" (radius,)."""

    kind: str
    dims: tuple[float, ...]
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quaternion: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)


def _shape_arrays(parts: list[Part]) -> dict:
    """``createCollisionShapeArray`` / ``createVisualShapeArray`` arguments of ``parts``."""
    if not 1 <= len(parts) <= MAX_PARTS:
        raise ValueError(f"a compound takes 1..{MAX_PARTS} parts, got {len(parts)}")
    kinds, extents, radii, lengths, offsets, quats = [], [], [], [], [], []
    for part in parts:
        if part.kind == "box":
            kinds.append(p.GEOM_BOX)
            extents.append(list(part.dims))
            radii.append(0.0)
            lengths.append(0.0)
        elif part.kind in ("cylinder", "sphere"):
            kinds.append(p.GEOM_CYLINDER if part.kind == "cylinder" else p.GEOM_SPHERE)
            extents.append([0.0, 0.0, 0.0])
            radii.append(part.dims[0])
            lengths.append(part.dims[1] if part.kind == "cylinder" else 0.0)
        else:
            raise ValueError(f"unknown part kind {part.kind!r}")
        offsets.append(list(part.offset))
        quats.append(list(part.quaternion))
    return {"shapeTypes": kinds, "radii": radii, "halfExtents": extents, "lengths": lengths,
            "offsets": offsets, "quats": quats}


def compound(client: int, parts: list[Part], mass: float, rgba, friction: float = 0.9,
             inertial_offset=(0.0, 0.0, 0.0), visual_parts: list[Part] | None = None) -> int:
    """Create one rigid body from several primitives.

    Parameters
    ----------
    client : int
        PyBullet client id.
    parts : list of Part
        Primitives in the body frame.
    mass : float
        kg; 0 makes a static body.
    rgba : sequence of 4 float
        Colour of every part.
    friction : float
        Lateral friction.
    inertial_offset : 3 floats
        Centre of mass in the body frame.
    visual_parts : list of Part, optional
        What the camera sees, when it is not ``parts`` (a detail that costs contacts and plays no
        part in the physics, such as a tape roll's hole).

    Returns
    -------
    int
        Body id, placed at the origin (teleport it with ``resetBasePositionAndOrientation``).
    """
    col_args = _shape_arrays(parts)
    vis_args = col_args if visual_parts is None else _shape_arrays(visual_parts)
    col = p.createCollisionShapeArray(
        col_args["shapeTypes"], radii=col_args["radii"], halfExtents=col_args["halfExtents"],
        lengths=col_args["lengths"], collisionFramePositions=col_args["offsets"],
        collisionFrameOrientations=col_args["quats"], physicsClientId=client,
    )
    vis = p.createVisualShapeArray(
        vis_args["shapeTypes"], radii=vis_args["radii"], halfExtents=vis_args["halfExtents"],
        lengths=vis_args["lengths"], visualFramePositions=vis_args["offsets"],
        visualFrameOrientations=vis_args["quats"], rgbaColors=[list(rgba)] * len(vis_args["shapeTypes"]),
        physicsClientId=client,
    )
    body = p.createMultiBody(mass, col, vis, [0, 0, 0], baseInertialFramePosition=list(inertial_offset),
                             physicsClientId=client)
    # resting objects sleep (no solver work) until something touches them: most of the speed
    p.changeDynamics(body, -1, lateralFriction=friction, spinningFriction=0.001,
                     rollingFriction=0.0001, activationState=p.ACTIVATION_STATE_ENABLE_SLEEPING,
                     physicsClientId=client)
    return body


def box(client: int, size, mass: float, rgba, friction: float = 0.9) -> int:
    """A solid box of full ``size`` (x, y, z)."""
    return compound(client, [Part("box", tuple(s / 2 for s in size))], mass, rgba, friction)


def cylinder(client: int, radius: float, height: float, mass: float, rgba,
             friction: float = 0.9) -> int:
    """A solid cylinder along its z axis, centred on its origin."""
    return compound(client, [Part("cylinder", (radius, height))], mass, rgba, friction)


def hollow_cylinder(client: int, outer_radius: float, inner_radius: float, height: float,
                    mass: float, rgba, segments: int = 14, base: float = 0.008) -> int:
    """An open-topped tube: ``segments`` wall boxes around a floor disk; origin at its bottom centre."""
    # only the floor touches the table (a box: box-box contacts are cheap, cylinder-box are not);
    # the walls stand on it
    floor = outer_radius * 0.72
    parts = [Part("box", (floor, floor, base / 2), (0.0, 0.0, base / 2))]
    parts += tube_wall_parts(outer_radius, inner_radius, base, height - base, segments)
    return compound(client, parts, mass, rgba, inertial_offset=(0.0, 0.0, height * 0.35))


def tube_wall_parts(outer_radius: float, inner_radius: float, bottom: float, height: float,
                    segments: int) -> list[Part]:
    """``segments`` boxes around the z axis forming a tube wall from z = ``bottom`` up ``height``."""
    thickness = outer_radius - inner_radius
    mid = (outer_radius + inner_radius) / 2
    half_width = mid * np.tan(np.pi / segments) * 1.08  # slight overlap closes the wall
    parts = []
    for k in range(segments):
        a = 2 * np.pi * k / segments
        quat = tuple(p.getQuaternionFromEuler([0, 0, a]))
        parts.append(Part("box", (thickness / 2, half_width, height / 2),
                          (mid * np.cos(a), mid * np.sin(a), bottom + height / 2), quat))
    return parts


def cross_parts(arm_length: float, arm_width: float, thickness: float) -> list[Part]:
    """Two crossed boxes (a plus sign) centred on the origin, flat in the xy plane."""
    return [
        Part("box", (arm_length / 2, arm_width / 2, thickness / 2)),
        Part("box", (arm_width / 2, arm_length / 2, thickness / 2)),
    ]


def sorter_box(client: int, size: float, height: float, wall: float, hole_length: float,
               hole_width: float, mass: float, rgba) -> int:
    """A hollow square box whose lid has a cross-shaped hole at its centre; origin at bottom centre.

    The lid is eight boxes around the hole: four corner squares and four blocks beyond the arm ends.
    """
    h = size / 2
    a, b = hole_length / 2, hole_width / 2
    lid_z = height - wall / 2
    parts = [Part("box", (h, h, wall / 2), (0.0, 0.0, wall / 2))]  # floor
    wall_h = height - 2 * wall  # walls stand on the floor, under the lid: one table contact
    for sx, sy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        half = (wall / 2, h, wall_h / 2) if sx else (h, wall / 2, wall_h / 2)
        parts.append(Part("box", half, (sx * (h - wall / 2), sy * (h - wall / 2), wall + wall_h / 2)))
    corner = (h - b) / 2
    for sx in (1, -1):
        for sy in (1, -1):
            parts.append(Part("box", (corner, corner, wall / 2),
                              (sx * (b + corner), sy * (b + corner), lid_z)))
    end = (h - a) / 2
    for s in (1, -1):
        parts.append(Part("box", (end, b, wall / 2), (s * (a + end), 0.0, lid_z)))
        parts.append(Part("box", (b, end, wall / 2), (0.0, s * (a + end), lid_z)))
    return compound(client, parts, mass, rgba, inertial_offset=(0.0, 0.0, height * 0.4))


def screwdriver(client: int, handle_radius: float, handle_length: float, shaft_radius: float,
                shaft_length: float, mass: float, rgba) -> int:
    """Handle along +z from the origin, shaft along -z (tip at ``-shaft_length``)."""
    parts = [
        Part("cylinder", (handle_radius, handle_length), (0.0, 0.0, handle_length / 2)),
        Part("cylinder", (shaft_radius, shaft_length), (0.0, 0.0, -shaft_length / 2)),
    ]
    # the handle holds most of the mass
    return compound(client, parts, mass, rgba, inertial_offset=(0.0, 0.0, handle_length * 0.35))
