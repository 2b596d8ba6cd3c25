"""Rotation representations used by the policies: 6-D (Zhou et al. 2019, COLUMNS), Euler, matrices.

Rotation axes come last (``(..., 3, 3)`` matrices, ``(..., 6)`` 6-D vectors, ``(..., 3)`` Euler
angles), so the same call serves one observation and a training batch. The 6-D, Gram-Schmidt and
geodesic functions take NumPy arrays or torch tensors (training augments in torch); Euler and
quaternion conversions are NumPy, through :class:`scipy.spatial.transform.Rotation`.

Conventions
-----------
* **6-D rotation** = the first two **columns** of the matrix, ``[R[:, 0], R[:, 1]]`` flattened to
  ``(r00, r10, r20, r01, r11, r21)``. pytorch3d's ``matrix_to_rotation_6d`` uses the first two
  *rows* instead; mixing the two gives ``R^T``.
* **Euler angles** are extrinsic ``xyz`` (roll about base x, then pitch about base y, then yaw about
  base z: ``R = Rz(yaw) Ry(pitch) Rx(roll)``), scipy's ``"xyz"`` and the Kortex API's
  ``theta_x, theta_y, theta_z``; angles in radians in ``(-pi, pi]``, pitch in ``[-pi/2, pi/2]``.

References
----------
Zhou, Barnes, Lu, Yang, Li (2019). On the continuity of rotation representations in neural
networks. CVPR.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import torch
from scipy.spatial.transform import Rotation

Array = np.ndarray | torch.Tensor

_EPS = 1e-8


def _lib(x: Array):
    return torch if isinstance(x, torch.Tensor) else np


def matrix_to_rotation_6d(matrix: Array) -> Array:
    """First two columns of ``matrix``, ``(..., 3, 3) -> (..., 6)``.

    Parameters
    ----------
    matrix : ndarray or Tensor, shape (..., 3, 3)

    Returns
    -------
    ndarray or Tensor, shape (..., 6)
        ``(R[0,0], R[1,0], R[2,0], R[0,1], R[1,1], R[2,1])``.
    """
    lib = _lib(matrix)
    cols = matrix[..., :, :2]  # (..., 3, 2)
    cols = cols.transpose(-1, -2) if lib is torch else np.swapaxes(cols, -1, -2)
    return cols.reshape(*matrix.shape[:-2], 6)


def gram_schmidt(a1: Array, a2: Array) -> Array:
    """Orthonormal, right-handed frame from two 3-vectors (Zhou et al. 2019, Eq. 15).

    Parameters
    ----------
    a1, a2 : ndarray or Tensor, shape (..., 3)
        Not necessarily unit or orthogonal; must not be parallel.

    Returns
    -------
    ndarray or Tensor, shape (..., 3, 3)
        Columns ``b1 = a1/|a1|``, ``b2 = unit(a2 - (b1.a2) b1)``, ``b3 = b1 x b2``; det = +1.
    """
    lib = _lib(a1)
    if lib is torch:
        b1 = a1 / a1.norm(dim=-1, keepdim=True).clamp_min(_EPS)
        u2 = a2 - (b1 * a2).sum(-1, keepdim=True) * b1
        b2 = u2 / u2.norm(dim=-1, keepdim=True).clamp_min(_EPS)
        b3 = torch.cross(b1, b2, dim=-1)
        return torch.stack((b1, b2, b3), dim=-1)
    b1 = a1 / np.maximum(np.linalg.norm(a1, axis=-1, keepdims=True), _EPS)
    u2 = a2 - np.sum(b1 * a2, axis=-1, keepdims=True) * b1
    b2 = u2 / np.maximum(np.linalg.norm(u2, axis=-1, keepdims=True), _EPS)
    b3 = np.cross(b1, b2)
    return np.stack((b1, b2, b3), axis=-1)


def rotation_6d_to_matrix(d6: Array) -> Array:
    """6-D vector (two columns) back to a rotation matrix by Gram-Schmidt.

    Parameters
    ----------
    d6 : ndarray or Tensor, shape (..., 6)
        As returned by :func:`matrix_to_rotation_6d`, or a network's noisy estimate of it.

    Returns
    -------
    ndarray or Tensor, shape (..., 3, 3)
        A proper rotation (orthonormal, det = +1).
    """
    return gram_schmidt(d6[..., 0:3], d6[..., 3:6])


EULER_SEQUENCE = "xyz"  # extrinsic roll-pitch-yaw, scipy's lowercase convention


def euler_to_matrix(euler: np.ndarray) -> np.ndarray:
    """Extrinsic ``xyz`` Euler angles (radians) to a matrix, ``R = Rz(yaw) Ry(pitch) Rx(roll)``.

    Parameters
    ----------
    euler : ndarray, shape (..., 3)
        ``(roll, pitch, yaw)`` about the fixed x, y, z axes; any real values (not wrapped first).

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    euler = np.asarray(euler, dtype=np.float64)
    flat = Rotation.from_euler(EULER_SEQUENCE, euler.reshape(-1, 3)).as_matrix()
    return flat.reshape(*euler.shape[:-1], 3, 3)


def matrix_to_euler(matrix: np.ndarray) -> np.ndarray:
    """Rotation matrix to extrinsic ``xyz`` Euler angles (radians).

    Parameters
    ----------
    matrix : ndarray, shape (..., 3, 3)

    Returns
    -------
    ndarray, shape (..., 3)
        ``(roll, pitch, yaw)``; roll and yaw in ``(-pi, pi]``, pitch in ``[-pi/2, pi/2]``.

    Notes
    -----
    At gimbal lock (``|pitch| = 90 deg``) roll and yaw are not separable; scipy then returns one
    valid pair (with a warning, silenced here). Demonstrations near pitch = +-90 deg make Euler
    targets jump; HITL-HGD's 6-D action has no such singularity.
    """
    matrix = np.asarray(matrix, dtype=np.float64)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        flat = Rotation.from_matrix(matrix.reshape(-1, 3, 3)).as_euler(EULER_SEQUENCE)
    return flat.reshape(*matrix.shape[:-2], 3)


def quaternion_to_matrix(quaternion_xyzw: np.ndarray) -> np.ndarray:
    """Quaternion ``(x, y, z, w)`` (scalar last, PyBullet's order) to a matrix (normalised first).

    Parameters
    ----------
    quaternion_xyzw : ndarray, shape (..., 4)

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    q = np.asarray(quaternion_xyzw, dtype=np.float64)
    flat = Rotation.from_quat(q.reshape(-1, 4)).as_matrix()
    return flat.reshape(*q.shape[:-1], 3, 3)


def matrix_to_quaternion(matrix: np.ndarray) -> np.ndarray:
    """Rotation matrix to a unit quaternion ``(x, y, z, w)`` with ``w >= 0``."""
    matrix = np.asarray(matrix, dtype=np.float64)
    flat = Rotation.from_matrix(matrix.reshape(-1, 3, 3)).as_quat(canonical=True)
    return flat.reshape(*matrix.shape[:-2], 4)


def wrap_angle(angle: Array) -> Array:
    """Wrap radians to ``[-pi, pi)``."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def geodesic_angle_deg(r_a: Array, r_b: Array) -> Array:
    """Angle of the relative rotation ``R_a^T R_b`` in degrees (0..180).

    Parameters
    ----------
    r_a, r_b : ndarray or Tensor, shape (..., 3, 3)

    Returns
    -------
    ndarray or Tensor, shape (...)

    Notes
    -----
    ``theta = arccos((trace(R_a^T R_b) - 1) / 2)``, with the cosine clipped to [-1, 1] against
    round-off.
    """
    lib = _lib(r_a)
    if lib is torch:
        trace = (r_a * r_b).sum(dim=(-1, -2))
        return torch.rad2deg(torch.acos(((trace - 1) / 2).clamp(-1.0, 1.0)))
    trace = np.sum(np.asarray(r_a) * np.asarray(r_b), axis=(-1, -2))
    return np.degrees(np.arccos(np.clip((trace - 1) / 2, -1.0, 1.0)))


def seam_distance_deg(matrix: np.ndarray) -> np.ndarray:
    """Angular distance (degrees, 0..90) of rotations from the extrinsic-xyz gimbal lock.

    Parameters
    ----------
    matrix : ndarray, shape (..., 3, 3)

    Returns
    -------
    ndarray, shape (...)
        ``90 - |pitch|``: the angle between ``R e_x`` and the nearest of ``+-e_z``, i.e. how far
        ``R`` is from the set where roll and yaw are not separable (pitch = +-90 deg).
    """
    r20 = np.clip(np.asarray(matrix, dtype=np.float64)[..., 2, 0], -1.0, 1.0)
    return 90.0 - np.degrees(np.abs(np.arcsin(r20)))


def _axis_rotations() -> np.ndarray:
    """The 24 rotations that permute the coordinate axes (signed permutation matrices, det +1)."""
    out = []
    for perm in ((0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0)):
        for signs in np.ndindex(2, 2, 2):
            m = np.zeros((3, 3))
            m[range(3), perm] = [1 - 2 * s for s in signs]
            if np.linalg.det(m) > 0:
                out.append(m)
    return np.asarray(out)


def seam_free_reference(matrices: np.ndarray) -> np.ndarray:
    """A reference rotation ``R_ref`` that keeps ``R_ref^T R`` of every given ``R`` far from the seam.

    Parameters
    ----------
    matrices : ndarray, shape (N, 3, 3)
        The orientations to represent (a policy's training labels).

    Returns
    -------
    ndarray, shape (3, 3)
        ``M C``: ``M`` is the chordal mean of the rotations (the rotation nearest to their sum, by
        SVD), ``C`` the one of the 24 axis-permuting rotations whose frame maximises the smallest
        :func:`seam_distance_deg` of ``(M C)^T R`` over the set.

    Notes
    -----
    Relative to their mean the orientations spread at most half their range about any axis, and
    choosing which of the mean's axes is called x, y, z puts the widest spread on roll or yaw,
    which have no singularity (docs/policy.md, "Euler seam").
    """
    matrices = np.asarray(matrices, dtype=np.float64).reshape(-1, 3, 3)
    u, _, vt = np.linalg.svd(matrices.sum(axis=0))
    mean = u @ np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))]) @ vt
    best, best_distance = mean, -1.0
    for c in _axis_rotations():
        ref = mean @ c
        distance = float(seam_distance_deg(ref.T @ matrices).min())
        if distance > best_distance + 1e-9:
            best, best_distance = ref, distance
    return best
