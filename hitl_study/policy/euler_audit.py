"""What HITL-D's Euler action does with a task's orientations: gimbal lock and wrap-around, measured.

HITL-D's action is absolute extrinsic-xyz Euler angles, min-max normalised per channel. A plan that
turns the tool half over (pouring) passes pitch = +-90 deg, where roll and yaw are not separable,
and roll / yaw cross +-180 deg, where they wrap. :func:`euler_sweep` walks a sequence of
orientations (the plan's, slerped in 1 deg steps) through that representation and reports, per
step, what a network would be asked to output. docs/stage2_tasks.md shows the results for the
pour and the scoop.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import torch
from scipy.spatial.transform import Rotation, Slerp

from hitl_study.policy import rotations
from hitl_study.policy.normalizer import MinMaxNormalizer

STEP = "step"
ROLL_DEG, PITCH_DEG, YAW_DEG = "roll_deg", "pitch_deg", "yaw_deg"
SEAM_DISTANCE_DEG = "seam_distance_deg"
JUMP_DEG = "jump_deg"
NORMALISED_JUMP = "normalised_jump"
ROUNDTRIP_ERROR_DEG = "roundtrip_error_deg"
SWEEP_COLUMNS = (STEP, ROLL_DEG, PITCH_DEG, YAW_DEG, SEAM_DISTANCE_DEG, JUMP_DEG, NORMALISED_JUMP,
                 ROUNDTRIP_ERROR_DEG)


def slerp_path(quaternions, step_deg: float = 1.0) -> np.ndarray:
    """Quaternions (xyzw) from each given orientation to the next along the shortest turn.

    Returns
    -------
    ndarray, shape (N, 4)
        About one orientation per ``step_deg`` of turn; the given ones included.
    """
    rots = Rotation.from_quat(np.asarray(quaternions, dtype=float))
    out = [rots[0].as_quat()]
    for a, b in zip(rots[:-1], rots[1:]):
        angle = np.degrees((a.inv() * b).magnitude())
        n = max(1, int(np.ceil(angle / step_deg)))
        pair = Rotation.from_quat(np.stack([a.as_quat(), b.as_quat()]))
        out.extend(Slerp([0.0, 1.0], pair)(np.linspace(0.0, 1.0, n + 1)[1:]).as_quat())
    return np.asarray(out)


def euler_sweep(quaternions, reference: np.ndarray | None = None) -> pd.DataFrame:
    """HITL-D's action along a path of orientations, with its normaliser fitted on the path.

    Parameters
    ----------
    quaternions : array, shape (N, 4)
        Tool orientations (xyzw, base frame), neighbours close together (:func:`slerp_path`).
    reference : ndarray (3, 3), optional
        ``R_ref``: the angles are those of ``R_ref^T R`` (the project's seam-free reference,
        :func:`~hitl_study.policy.rotations.seam_free_reference`). None: the raw angles of ``R``.

    Returns
    -------
    DataFrame
        One row per orientation: ``step``; ``roll_deg``, ``pitch_deg``, ``yaw_deg`` (the action,
        degrees); ``seam_distance_deg`` (90 - |pitch|: 0 at gimbal lock); ``jump_deg`` (largest
        change of one angle from the previous row: a continuous path turns 1 deg per row, so
        tens of degrees are a discontinuity); ``normalised_jump`` (the same in the min-max
        normalised action, whose range is 2); ``roundtrip_error_deg`` (geodesic angle between
        the orientation and the one the normalised action decodes back to).

    Notes
    -----
    The normaliser is :class:`~hitl_study.policy.normalizer.MinMaxNormalizer` with circular
    channels, as the HITL-D policy has it: each angle re-centred on its circular mean and wrapped,
    then scaled to [-1, 1].
    """
    matrices = rotations.quaternion_to_matrix(np.asarray(quaternions, dtype=float))
    local = matrices if reference is None else np.asarray(reference).T @ matrices
    euler = rotations.matrix_to_euler(local)
    norm = MinMaxNormalizer(3, (True, True, True)).fit(torch.as_tensor(euler))
    normalised = norm.normalize(torch.as_tensor(euler, dtype=torch.float32))
    decoded = rotations.euler_to_matrix(norm.unnormalize(normalised).double().numpy())
    if reference is not None:
        decoded = np.asarray(reference) @ decoded
    degrees = np.degrees(euler)
    jump = np.r_[0.0, np.abs(np.diff(degrees, axis=0)).max(axis=1)]
    n_jump = np.r_[0.0, np.abs(np.diff(normalised.numpy(), axis=0)).max(axis=1)]
    return pd.DataFrame({
        STEP: np.arange(len(euler)), ROLL_DEG: degrees[:, 0], PITCH_DEG: degrees[:, 1],
        YAW_DEG: degrees[:, 2], SEAM_DISTANCE_DEG: rotations.seam_distance_deg(local),
        JUMP_DEG: jump, NORMALISED_JUMP: n_jump,
        ROUNDTRIP_ERROR_DEG: rotations.geodesic_angle_deg(decoded, matrices),
    }, columns=list(SWEEP_COLUMNS))


def summarise(sweep: pd.DataFrame, jump_limit_deg: float = 10.0) -> dict:
    """The figures of a sweep: how close it came to the seam and how it jumped.

    Returns
    -------
    dict
        steps, min_seam_distance_deg, max_jump_deg, jumps (rows whose ``jump_deg`` exceeds
        ``jump_limit_deg``), max_normalised_jump, max_roundtrip_error_deg, pitch_range_deg.
    """
    return {
        "steps": int(len(sweep)),
        "min_seam_distance_deg": round(float(sweep[SEAM_DISTANCE_DEG].min()), 2),
        "max_jump_deg": round(float(sweep[JUMP_DEG].max()), 1),
        "jumps": int((sweep[JUMP_DEG] > jump_limit_deg).sum()),
        "max_normalised_jump": round(float(sweep[NORMALISED_JUMP].max()), 3),
        "max_roundtrip_error_deg": round(float(sweep[ROUNDTRIP_ERROR_DEG].max()), 4),
        "pitch_range_deg": [round(float(sweep[PITCH_DEG].min()), 1), round(float(sweep[PITCH_DEG].max()), 1)],
    }
