"""One PyBullet physics client: table, robot and named objects.

Every :class:`World` has its own client id (``p.connect(p.DIRECT)`` unless ``gui=True``) and passes
it to every call, so several worlds can live in one process. The robot base is the world origin and
the table top is the plane z = 0, so base-frame and world coordinates are the same.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pybullet as p

from hitl_study.sim.meshes import DEFAULT_ARM_MESHES, check_arm_meshes
from hitl_study.sim.robot import Gen3

TABLE_SIZE = (1.4, 1.4, 0.05)  # x, y, thickness
TABLE_CENTER_XY = (0.45, 0.0)  # the robot sits near the back edge, mid-width


@dataclass
class SegmentTarget:
    """What a segmentation prompt maps to: a body and optionally some of its links (None = all)."""

    body: int
    links: tuple[int, ...] | None = None


@dataclass
class World:
    """A physics client with the table and the robot.

    Parameters
    ----------
    gui : bool
        Open the PyBullet window instead of headless DIRECT mode.
    control_hz, physics_hz : float
        Control tick rate and physics rate; ``physics_hz / control_hz`` physics steps per tick.
    arm_meshes : {"decimated", "full"}
        Visual meshes of the arm: decimated (the default, :mod:`hitl_study.sim.meshes`) or
        rtb-data's full ones. Collision geometry is the same either way.
    gui_view : GuiView, optional
        Where the viewer looks (GUI only); put back after every :meth:`rebuild`, which resets it.
    debug_view : bool
        Keep PyBullet's side panels and buffer previews (GUI only); hidden by default, since a
        participant should see the task alone.
    """

    gui: bool = False
    control_hz: float = 30.0
    physics_hz: float = 240.0
    arm_meshes: str = DEFAULT_ARM_MESHES
    gui_view: Any = None
    debug_view: bool = False
    client: int = field(init=False)
    robot: Gen3 = field(init=False)
    table: int = field(init=False)
    objects: dict[str, int] = field(init=False, default_factory=dict)
    prompts: dict[str, list[SegmentTarget]] = field(init=False, default_factory=dict)
    ticks: int = field(init=False, default=0)
    _com: dict[str, np.ndarray] = field(init=False, default_factory=dict)
    # object name -> (position, quaternion) / (linear, angular) since the simulation last changed:
    # the plan, the checks and the logged row read each pose several times per tick
    _poses: dict[str, tuple] = field(init=False, default_factory=dict)
    _velocities: dict[str, tuple] = field(init=False, default_factory=dict)

    def __post_init__(self) -> None:
        ratio = self.physics_hz / self.control_hz
        if self.control_hz <= 0 or self.physics_hz <= 0 or abs(ratio - round(ratio)) > 1e-9:
            raise ValueError(
                f"physics_hz ({self.physics_hz}) must be a positive multiple of control_hz "
                f"({self.control_hz})"
            )
        check_arm_meshes(self.arm_meshes)
        self.substeps = int(round(ratio))
        self.client = p.connect(p.GUI if self.gui else p.DIRECT)
        self._populate()

    def rebuild(self) -> None:
        """Empty the simulation and build table and robot again (same client id).

        A fresh simulation forgets contact caches, so a layout built after it evolves exactly like
        the same layout in a new world (teleporting objects alone leaves warm-started contacts).
        Task objects must be created again (:meth:`Task.build` does so).
        """
        p.resetSimulation(physicsClientId=self.client)
        self._moved()
        self.objects.clear()
        self.prompts.clear()
        self._com.clear()
        self._populate()

    def _populate(self) -> None:
        c = self.client
        p.setGravity(0, 0, -9.81, physicsClientId=c)
        p.setTimeStep(1.0 / self.physics_hz, physicsClientId=c)
        p.setPhysicsEngineParameter(numSolverIterations=50, deterministicOverlappingPairs=1,
                                    physicsClientId=c)
        half = [s / 2 for s in TABLE_SIZE]
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=c)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=[0.62, 0.5, 0.38, 1],
                                  physicsClientId=c)
        self.table = p.createMultiBody(
            0, col, vis, [TABLE_CENTER_XY[0], TABLE_CENTER_XY[1], -half[2]], physicsClientId=c
        )
        p.changeDynamics(self.table, -1, lateralFriction=0.8, physicsClientId=c)
        self.robot = Gen3(c, control_hz=self.control_hz, arm_meshes=self.arm_meshes)
        if self.gui:
            self.show_view()
        r = self.robot
        self.prompts["gripper"] = [SegmentTarget(r.body, tuple(r.gripper_links))]
        self.prompts["forearm marker"] = [SegmentTarget(r.body, (r.marker_link,))]
        self.prompts["robot"] = [SegmentTarget(r.body)]
        self.prompts["table"] = [SegmentTarget(self.table)]

    def show_view(self) -> None:
        """Frame the viewer on ``gui_view`` and hide the debug panels unless ``debug_view``."""
        c = self.client
        if not self.debug_view:
            for flag in (p.COV_ENABLE_GUI, p.COV_ENABLE_RGB_BUFFER_PREVIEW,
                         p.COV_ENABLE_DEPTH_BUFFER_PREVIEW,
                         p.COV_ENABLE_SEGMENTATION_MARK_PREVIEW):
                p.configureDebugVisualizer(flag, 0, physicsClientId=c)
        view = self.gui_view
        if view is not None:
            p.resetDebugVisualizerCamera(view.distance_m, view.yaw_deg, view.pitch_deg,
                                         list(view.target), physicsClientId=c)

    @property
    def time_s(self) -> float:
        """Simulated time since the last :meth:`reset_clock`, seconds."""
        return self.ticks / self.control_hz

    def reset_clock(self) -> None:
        """Start the trial clock at zero."""
        self.ticks = 0

    def add_object(self, name: str, body: int) -> int:
        """Register a task object under ``name`` (also its segmentation prompt)."""
        if name in self.objects:
            raise ValueError(f"object {name!r} already exists")
        self.objects[name] = body
        self.prompts[name] = [SegmentTarget(body)]
        # PyBullet reports and sets the pose of the centre of mass; we speak of the body frame
        self._com[name] = np.array(p.getDynamicsInfo(body, -1, physicsClientId=self.client)[3])
        return body

    def _moved(self) -> None:
        """Forget the cached poses and velocities: the simulation has changed."""
        self._poses.clear()
        self._velocities.clear()

    def object_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Body-frame position (3,) and quaternion xyzw (4,) of a named object, base frame.

        Read from PyBullet once per simulation state (step, teleport, rebuild); the arrays
        returned are copies, so a caller may change them.
        """
        pose = self._poses.get(name)
        if pose is None:
            pos, quat = p.getBasePositionAndOrientation(self.objects[name], physicsClientId=self.client)
            rot = np.array(p.getMatrixFromQuaternion(quat)).reshape(3, 3)
            pose = self._poses[name] = (np.array(pos) - rot @ self._com[name], np.array(quat))
        return pose[0].copy(), pose[1].copy()

    def set_object_pose(self, name: str, position, quaternion=(0, 0, 0, 1)) -> None:
        """Teleport a named object's body frame (velocity zeroed)."""
        body = self.objects[name]
        rot = np.array(p.getMatrixFromQuaternion(list(quaternion))).reshape(3, 3)
        com = np.asarray(position, dtype=float) + rot @ self._com[name]
        p.resetBasePositionAndOrientation(body, com.tolist(), list(quaternion),
                                          physicsClientId=self.client)
        p.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0], physicsClientId=self.client)
        self._moved()

    def object_velocity(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Linear and angular velocity (3,) each of a named object (cached like :meth:`object_pose`)."""
        vel = self._velocities.get(name)
        if vel is None:
            lin, ang = p.getBaseVelocity(self.objects[name], physicsClientId=self.client)
            vel = self._velocities[name] = (np.array(lin), np.array(ang))
        return vel[0].copy(), vel[1].copy()

    def grasped_object(self) -> str | None:
        """Name of the object in the grasp constraint, or None."""
        body = self.robot.grasped_body
        return next((n for n, b in self.objects.items() if b == body), None)

    def bodies_below(self, z: float) -> list[int]:
        """Ids of the bodies whose every link's bounding box lies wholly below height ``z``."""
        c = self.client
        below = []
        for index in range(p.getNumBodies(physicsClientId=c)):
            body = p.getBodyUniqueId(index, physicsClientId=c)
            links = range(-1, p.getNumJoints(body, physicsClientId=c))
            if max(p.getAABB(body, link, physicsClientId=c)[1][2] for link in links) < z:
                below.append(body)
        return below

    def tick(self) -> None:
        """One control tick: IK on the current command, then the physics sub-steps."""
        self.robot.control_tick()
        for _ in range(self.substeps):
            p.stepSimulation(physicsClientId=self.client)
        self._moved()
        self.robot.moved()
        self.ticks += 1

    def settle(self, seconds: float = 0.5) -> None:
        """Let objects come to rest with the robot holding still (does not advance the clock)."""
        for _ in range(int(seconds * self.physics_hz)):
            p.stepSimulation(physicsClientId=self.client)
        self._moved()
        self.robot.moved()

    def close(self) -> None:
        """Disconnect the physics client (idempotent)."""
        if self.client >= 0 and p.isConnected(self.client):
            p.disconnect(self.client)
        self.client = -1
