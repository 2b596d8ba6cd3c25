"""A fixed RGB-D camera (RealSense D435i-like) rendered on demand with PyBullet's TinyRenderer.

Point clouds come out in the camera frame (OpenCV convention: x right, y down, z forward) or in the
robot base frame, with colours and the simulator's segmentation labels (the ground-truth stand-in for
prompted segmentation).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import pybullet as p

# D435i colour stream at 640x480: fx = fy ~ 615 px, principal point at the centre (our rounding)
D435I_FX_640 = 615.0
# colour byte -> [0, 1]: the same division as ``byte.astype(float) / 255.0``, done once per value
_UNIT_COLOUR = np.arange(256, dtype=float) / 255.0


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
        self._offsets: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}
        # flat positions of the R, G, B bytes in the RGBA image: one np.take copies them several
        # times faster than ``rgba[..., :3].copy()``'s strided copy (the same bytes)
        pixel = np.arange(c.width * c.height, dtype=np.intp)[:, None] * 4
        self._rgb_bytes = (pixel + np.arange(3)).reshape(-1)

    def render(self, hidden: Sequence[int] = ()) -> Frame:
        """Render RGB, metric depth and segmentation (TinyRenderer, works headless).

        Parameters
        ----------
        hidden : sequence of int
            Bodies left out of this image (drawn fully transparent, which TinyRenderer skips,
            and given their colours back after it): where they were, the image shows what lies
            behind them. For the bodies an observation discards anyway
            (:meth:`hitl_study.sim.scene.TaskScene.bodies_below`); their pixels are most of a
            frame's cost (docs/simulation.md, "Observation speed").

        Returns
        -------
        Frame
        """
        c = self.config
        self.renders += 1
        with _left_out(self.client, hidden):
            _, _, rgba, depth_buf, seg = p.getCameraImage(
                c.width, c.height, self._view, self._proj, renderer=p.ER_TINY_RENDERER,
                flags=p.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX, physicsClientId=self.client,
            )
        # PyBullet hands over fresh uint8 / float32 / int32 arrays: no copy where none is needed
        rgba = np.reshape(rgba, (c.height, c.width, 4)).astype(np.uint8, copy=False)
        depth_buf = np.reshape(depth_buf, (c.height, c.width))
        seg = np.reshape(seg, (c.height, c.width)).astype(np.int64)
        depth = c.far * c.near / (c.far - (c.far - c.near) * depth_buf)
        if c.depth_noise_per_m2 > 0:
            depth = depth + self._rng.normal(0.0, 1.0, depth.shape) * c.depth_noise_per_m2 * depth**2
        background = seg < 0
        depth = np.where(~background & (depth_buf < 1.0 - 1e-7), depth, np.inf)
        # object id in the low 24 bits, link index + 1 above; -1 where nothing was drawn (in place:
        # the same values as np.where, without two more image-sized temporaries each)
        body = seg & ((1 << 24) - 1)
        body[background] = -1
        link = seg >> 24
        link -= 1
        link[background] = -1
        rgb = rgba.reshape(-1).take(self._rgb_bytes).reshape(c.height, c.width, 3)
        return Frame(rgb, depth, body, link)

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
        fx, fy = self.config.focal
        # flat indices of the valid pixels, in the row-major order np.nonzero gives; np.take on
        # them is several times faster than boolean-mask indexing (the values are the same)
        pixels = np.flatnonzero(np.isfinite(frame.depth))
        z = frame.depth.reshape(-1).take(pixels)
        u_offset, v_offset = self._pixel_offsets(frame.depth.shape)
        # the same operations as (u + 0.5 - width / 2) * z / fx, the offsets computed once
        xyz = np.empty((len(pixels), 3))
        np.multiply(u_offset.take(pixels), z, out=xyz[:, 0])
        xyz[:, 0] /= fx
        np.multiply(v_offset.take(pixels), z, out=xyz[:, 1])
        xyz[:, 1] /= fy
        xyz[:, 2] = z
        name = "camera"
        if in_base:
            xyz = xyz @ self.rotation.T
            xyz += self.position  # in place: a second (N, 3) array costs more than the sum
            name = "base"
        rgb = _UNIT_COLOUR.take(frame.rgb.reshape(-1, 3).take(pixels, axis=0))
        return PointCloud(xyz, rgb, frame.body.reshape(-1).take(pixels),
                          frame.link.reshape(-1).take(pixels), name)

    def _pixel_offsets(self, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
        """Per pixel (flat, row-major) ``u + 0.5 - width / 2`` and ``v + 0.5 - height / 2``.

        The +0.5 (pixel centres) is half a pixel off where TinyRenderer samples (docs/simulation.md,
        "Decimated arm meshes"); the policies were trained on clouds made so, and it stays.
        """
        offsets = self._offsets.get(shape)
        if offsets is None:
            c = self.config
            v, u = np.indices(shape).reshape(2, -1)
            offsets = self._offsets[shape] = (u + 0.5 - c.width / 2, v + 0.5 - c.height / 2)
        return offsets


@contextmanager
def _left_out(client: int, bodies: Sequence[int]) -> Iterator[None]:
    """Every visual shape of ``bodies`` transparent inside the block, its own colour again after."""
    shapes = []
    for body in bodies:
        per_link: dict[int, int] = {}
        for row in p.getVisualShapeData(body, physicsClientId=client):
            link = row[1]
            shapes.append((body, link, per_link.setdefault(link, 0), row[7]))
            per_link[link] += 1
    for body, link, index, _ in shapes:
        p.changeVisualShape(body, link, shapeIndex=index, rgbaColor=(1.0, 1.0, 1.0, 0.0),
                            physicsClientId=client)
    try:
        yield
    finally:
        for body, link, index, colour in shapes:
            p.changeVisualShape(body, link, shapeIndex=index, rgbaColor=colour, physicsClientId=client)
