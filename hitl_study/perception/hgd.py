"""The HITL-HGD state: centroid differences and the gripper-object alignment error."""

from __future__ import annotations

import numpy as np


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 1e-12)


def alignment_error(p_forearm, p_ee, p_obj) -> float:
    """How far the gripper points away from an object.

    Parameters
    ----------
    p_forearm, p_ee, p_obj : 3 floats
        Centroids of the forearm marker, the gripper (end effector) and the object.

    Returns
    -------
    float
        In [0, 2]: 0 when the object lies straight ahead of the gripper, 2 when straight behind.

    Notes
    -----
    e = || unit(p_forearm - p_ee) - unit(p_ee - p_obj) ||_2 (thesis Eq. 4.1). The forearm-to-gripper
    direction is the pointing axis; a zero-length difference counts as a zero unit vector.
    """
    a = _unit(np.asarray(p_forearm, float) - np.asarray(p_ee, float))
    b = _unit(np.asarray(p_ee, float) - np.asarray(p_obj, float))
    return float(np.linalg.norm(a - b))


def constraint_vector(gripper_centroid, forearm_centroid, object_centroids) -> np.ndarray:
    """The HGD state: per object, the gripper -> object centroid difference and the alignment error.

    Parameters
    ----------
    gripper_centroid, forearm_centroid : 3 floats
    object_centroids : sequence of 3-float or dict name -> 3-float (insertion order kept)

    Returns
    -------
    ndarray, (4 * K,)
        [dx_1, dy_1, dz_1, ..., dx_K, dy_K, dz_K, e_1, ..., e_K] with d = p_obj - p_gripper.
    """
    objs = list(object_centroids.values()) if isinstance(object_centroids, dict) else list(object_centroids)
    g = np.asarray(gripper_centroid, float)
    diffs = [np.asarray(o, float) - g for o in objs]
    errors = [alignment_error(forearm_centroid, g, o) for o in objs]
    return np.concatenate([np.ravel(diffs), errors]) if objs else np.zeros(0)
