"""A fixed RGB-D camera (RealSense D435i-like) rendered on demand with PyBullet's TinyRenderer.

Point clouds come out in the camera frame (OpenCV convention: x right, y down, z forward) or in the
robot base frame, with colours and the simulator's segmentation labels (the ground-truth stand-in for
prompted segmentation).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as p

# D435i colour stream at 640x480: fx = fy ~ 615 px, principal point at the centre (our rounding)
D435I_FX_640 = 615.0


@dataclass(frozen=True)
class CameraConfig:
    """Camera placement, resolution, intrinsics and depth noise.

    Attributes
    ----------
    width, height : int
        Image size, pixels.
    fx, fy : float or None
        Focal lengths, pixels; None scales the D435i's 615 px at 640 px width.
    eye, target, up : 3 floats
        Camera position, the point it looks at, and the up direction (base frame, m).
    near, far : float
        Clipping planes, m (the D435i's minimum range is ~0.2 m).
    depth_noise_per_m2 : float
        Standard deviation of depth noise as a multiple of depth squared (sigma = k z^2; stereo
        depth error grows with z^2). 0 disables it.
    noise_seed : int
        Seed of the depth-noise generator.
    """

    width: int = 320
    height: int = 240
    fx: float | None = None
    fy: float | None = None
    eye: tuple[float, float, float] = (1.15, -0.45, 0.65)
    target: tuple[float, float, float] = (0.45, 0.0, 0.02)
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    near: float = 0.1
    far: float = 3.0
    depth_noise_per_m2: float = 0.0
    noise_seed: int = 0

    def __post_init__(self) -> None:
        if self.width < 8 or self.height < 8:
            raise ValueError(f"camera resolution {self.width}x{self.height} is below 8x8 pixels")
        if not 0 < self.near < self.far:
            raise ValueError(f"camera clipping planes need 0 < near < far, got {self.near}, {self.far}")
        if self.depth_noise_per_m2 < 0:
            raise ValueError("depth_noise_per_m2 must be >= 0")

    @property
    def focal(self) -> tuple[float, float]:
        """(fx, fy) in pixels."""
        scale = self.width / 640.0
        fx = self.fx if self.fx is not None else D435I_FX_640 * scale
        fy = self.fy if self.fy is not None else fx
        return fx, fy


#: The camera of study sessions and of recorded demonstrations: the same view and resolution, so a
#: policy sees in a session what it was trained on. 160x120 renders in ~26 ms here (320x240: ~38 ms,
#: docs/simulation.md) and still gives ~15k points on the task area.
STUDY_CAMERA = CameraConfig(width=160, height=120)


@dataclass(frozen=True)
class Frame:
    """One rendered image set.

    Attributes
    ----------
    rgb : ndarray, (H, W, 3) uint8
    depth : ndarray, (H, W) float
        Metric depth along the optical axis, m (noisy when configured); ``inf`` where nothing was hit.
    body, link : ndarray, (H, W) int
        Body id and link index per pixel (-1 base link; body -1 for background).
    """

    rgb: np.ndarray
    depth: np.ndarray
    body: np.ndarray
    link: np.ndarray


@dataclass(frozen=True)
class PointCloud:
    """Points with colours and labels.

    Attributes
    ----------
    xyz : ndarray, (N, 3) float
        Positions, m, in ``frame``.
    rgb : ndarray, (N, 3) float
        Colours in [0, 1].
    body, link : ndarray, (N,) int
        Segmentation labels of each point.
    frame : str
        "base" or "camera".
    """

    xyz: np.ndarray
    rgb: np.ndarray
    body: np.ndarray
    link: np.ndarray
    frame: str = "base"

    def __len__(self) -> int:
        return len(self.xyz)

    def select(self, mask: np.ndarray) -> "PointCloud":
        """The points where ``mask`` is True."""
        return PointCloud(self.xyz[mask], self.rgb[mask], self.body[mask], self.link[mask], self.frame)


class Camera:
    """A fixed camera in one PyBullet client.

    Parameters
    ----------
    client : int
        PyBullet client id.
    config : CameraConfig, optional
    """

    def __init__(self, client: int, config: CameraConfig | None = None) -> None:
        self.client = client
        self.config = config or CameraConfig()
        c = self.config
        self._view = p.computeViewMatrix(c.eye, c.target, c.up, physicsClientId=client)
        fx, fy = c.focal
        fov_y = np.degrees(2 * np.arctan(c.height / (2 * fy)))
        aspect = (c.width / fx) / (c.height / fy)
        self._proj = p.computeProjectionMatrixFOV(fov_y, aspect, c.near, c.far,
                                                  physicsClientId=client)
        self._rng = np.random.default_rng(c.noise_seed)
        forward = np.subtract(c.target, c.eye)
        forward /= np.linalg.norm(forward)
        right = np.cross(forward, c.up)
        right /= np.linalg.norm(right)
        down = np.cross(forward, right)
        self.rotation = np.column_stack([right, down, forward])  # camera -> base
        self.position = np.asarray(c.eye, dtype=float)
        self.renders = 0  # images rendered so far (rendering happens only when asked)

    def render(self) -> Frame:
        """Render RGB, metric depth and segmentation (TinyRenderer, works headless).

        Returns
        -------
        Frame
        """
        c = self.config
        self.renders += 1
        _, _, rgba, depth_buf, seg = p.getCameraImage(
            c.width, c.height, self._view, self._proj, renderer=p.ER_TINY_RENDERER,
            flags=p.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX, physicsClientId=self.client,
        )
        rgba = np.reshape(rgba, (c.height, c.width, 4)).astype(np.uint8)
        depth_buf = np.reshape(depth_buf, (c.height, c.width))
        seg = np.reshape(seg, (c.height, c.width)).astype(np.int64)
        depth = c.far * c.near / (c.far - (c.far - c.near) * depth_buf)
        if c.depth_noise_per_m2 > 0:
            depth = depth + self._rng.normal(0.0, 1.0, depth.shape) * c.depth_noise_per_m2 * depth**2
        hit = (seg >= 0) & (depth_buf < 1.0 - 1e-7)
        depth = np.where(hit, depth, np.inf)
        body = np.where(seg >= 0, seg & ((1 << 24) - 1), -1)
        link = np.where(seg >= 0, (seg >> 24) - 1, -1)
        return Frame(rgba[..., :3].copy(), depth, body, link)

    def point_cloud(self, frame: Frame, in_base: bool = True) -> PointCloud:
        """Back-project a frame's valid pixels.

        Parameters
        ----------
        frame : Frame
        in_base : bool
            Base-frame points (True) or camera-frame points (False).

        Returns
        -------
        PointCloud
        """
        c = self.config
        fx, fy = c.focal
        valid = np.isfinite(frame.depth)
        v, u = np.nonzero(valid)
        z = frame.depth[valid]
        x = (u + 0.5 - c.width / 2) * z / fx
        y = (v + 0.5 - c.height / 2) * z / fy
        xyz = np.column_stack([x, y, z])
        name = "camera"
        if in_base:
            xyz = xyz @ self.rotation.T + self.position
            name = "base"
        rgb = frame.rgb[valid].astype(float) / 255.0
        return PointCloud(xyz, rgb, frame.body[valid], frame.link[valid], name)
