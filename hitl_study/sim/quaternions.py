"""Scalar-last unit quaternions (x, y, z, w) in plain NumPy for the per-tick hot paths.

scipy's ``Rotation`` costs tens of microseconds per object; the control loop builds several per
tick, which made the Python side slower than the physics. These few functions do the same work for
single rotations; tests check them against scipy.
"""

from __future__ import annotations

import numpy as np


def multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` (apply ``b`` first, then ``a``)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ])


def conjugate(q: np.ndarray) -> np.ndarray:
    """Inverse of a unit quaternion."""
    return np.array([-q[0], -q[1], -q[2], q[3]])


def from_rotvec(v: np.ndarray) -> np.ndarray:
    """Quaternion of the rotation vector ``v`` (axis times angle, rad)."""
    angle = float(np.linalg.norm(v))
    if angle < 1e-12:
        return np.array([0.5 * v[0], 0.5 * v[1], 0.5 * v[2], 1.0]) / np.sqrt(1 + 0.25 * angle**2)
    s = np.sin(0.5 * angle) / angle
    return np.array([v[0] * s, v[1] * s, v[2] * s, np.cos(0.5 * angle)])


def to_rotvec(q: np.ndarray) -> np.ndarray:
    """Rotation vector of ``q``, angle in [0, pi] (the shorter way round)."""
    q = q if q[3] >= 0 else -q
    norm = float(np.linalg.norm(q[:3]))
    if norm < 1e-12:
        return 2.0 * q[:3]
    return q[:3] * (2.0 * np.arctan2(norm, q[3]) / norm)


def to_matrix(q: np.ndarray) -> np.ndarray:
    """3x3 rotation matrix of ``q``."""
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``v`` rotated by ``q``."""
    return to_matrix(q) @ np.asarray(v, dtype=float)
