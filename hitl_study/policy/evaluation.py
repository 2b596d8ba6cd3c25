"""Measuring a trained policy on demonstration frames: orientation error, its split by the Euler
seam, and how many of the sampled points land on each object.

The error of a frame is the geodesic angle between the policy's orientation and the frame's label
(the demonstrated orientation ``label_lead_s`` later, :func:`~hitl_study.policy.observations.label_quaternions`).
``train-all`` writes these figures into ``policies/summary.json`` (docs/policy.md).
"""

from __future__ import annotations

import numpy as np

from hitl_study.policy import keys as K
from hitl_study.policy.dataset import Demonstrations, subsample_indices
from hitl_study.policy.modeling import DiffusionPolicy, action_to_matrix
from hitl_study.policy.observations import build_training_set, step_observation
from hitl_study.policy.rotations import geodesic_angle_deg, seam_distance_deg

SEAM_BINS_DEG = (0.0, 8.0, 20.0, 45.0, 90.0)
"""Edges of the seam split: distance of the target from pitch = +-90 deg in the absolute (base
frame) extrinsic-xyz convention; 8 deg is where roll and yaw spread over the whole circle."""


def error_figures(err: np.ndarray) -> dict:
    """``median_deg``, ``p90_deg``, ``mean_deg`` and ``frames`` of per-frame errors (degrees)."""
    err = np.asarray(err, dtype=float)
    if len(err) == 0:
        return {"median_deg": None, "p90_deg": None, "mean_deg": None, "frames": 0}
    return {"median_deg": round(float(np.median(err)), 2), "p90_deg": round(float(np.percentile(err, 90)), 2),
            "mean_deg": round(float(np.mean(err)), 2), "frames": int(len(err))}


def frame_errors(policy: DiffusionPolicy, demos: Demonstrations, episodes: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame orientation error of ``policy`` on the subsampled frames of ``episodes``.

    Returns
    -------
    err : ndarray (F,)
        Degrees.
    targets : ndarray (F, 3, 3)
        The labels as base-frame rotation matrices.
    """
    data = build_training_set(policy.config, demos, episodes=episodes, show_progress=False)
    preds = [policy.predict_batch({K.OBS_POINT_CLOUD: data[K.OBS_POINT_CLOUD][i:i + 64],
                                   K.OBS_STATE: data[K.OBS_STATE][i:i + 64]})
             for i in range(0, len(data[K.ACTION]), 64)]
    targets = action_to_matrix(policy.config, data[K.ACTION])
    return geodesic_angle_deg(np.concatenate(preds), targets), targets


def seam_split(err: np.ndarray, targets: np.ndarray, bins=SEAM_BINS_DEG) -> list[dict]:
    """Errors grouped by the targets' distance from the absolute extrinsic-xyz seam.

    Returns
    -------
    list of dict
        Per bin: ``seam_distance_deg`` (``"lo-hi"``), then :func:`error_figures` of its frames.
    """
    distance = seam_distance_deg(targets)
    out = []
    for lo, hi in zip(bins[:-1], bins[1:]):
        inside = (distance >= lo) & ((distance < hi) | (hi == bins[-1]))
        out.append({"seam_distance_deg": f"{lo:g}-{hi:g}", **error_figures(err[inside])})
    return out


def policy_seam_distance_deg(config, targets: np.ndarray) -> float:
    """Smallest distance from the seam of the targets in the policy's own convention (``R_ref^T R``)."""
    from hitl_study.policy.modeling import reference_matrix

    ref = reference_matrix(config)
    relative = targets if ref is None else ref.T @ targets
    return round(float(seam_distance_deg(relative).min()), 1) if len(targets) else float("nan")


def points_per_prompt(config, demos: Demonstrations, episodes: list[int], every: int = 16) -> dict:
    """How many of a HITL-D observation's points lie on each labelled prompt.

    The stored label of each row rides along the observation pipeline as a seventh column, so
    the counts are those of the observation the policy is given.

    Parameters
    ----------
    config : HitlDConfig
    demos : Demonstrations
        With ``point_labels``.
    episodes : list of int
    every : int
        Use every ``every``-th subsampled frame.

    Returns
    -------
    dict
        prompt -> ``mean``, ``min`` (points of ``n_points``, repeats included) and
        ``distinct_mean`` (different points), over the frames used; ``"frames"``.
    """
    indices = subsample_indices(demos.episode_ends, config.training.subsample_steps, episodes)[::every]
    prompts = demos.point_label_prompts
    counts: dict[str, list] = {p: [] for p in prompts.values()}
    distinct: dict[str, list] = {p: [] for p in prompts.values()}
    steps = demos.steps(indices)
    for j in range(len(indices)):
        labels = steps[K.POINT_LABELS][j]
        step = {K.POINT_CLOUD: np.concatenate([steps[K.POINT_CLOUD][j], labels[:, None]], axis=1),
                K.EE_POSITION: steps[K.EE_POSITION][j], K.POINT_LABELS: labels,
                K.CENTROIDS: {p: c[j] for p, c in steps[K.CENTROIDS].items()}}
        obs = step_observation(config, step, demos)[K.OBS_POINT_CLOUD]
        for label, prompt in prompts.items():
            on = obs[:, -1] == label
            counts[prompt].append(int(on.sum()))
            distinct[prompt].append(len(np.unique(obs[on, :3], axis=0)))
    out = {p: {"mean": round(float(np.mean(c)), 1), "min": int(np.min(c)),
               "distinct_mean": round(float(np.mean(distinct[p])), 1)} for p, c in counts.items() if c}
    out["frames"] = int(len(indices))
    return out


def lead_tracking_error(demos: Demonstrations, episodes: list[int], leads_s, *, gain: float, dead_band_rad: float,
                        caps, control_hz: float = 30.0, policy_hz: float = 10.0) -> dict:
    """How closely the shared orientation law reproduces a demonstration fed a perfect policy with a lead.

    The arm follows the demonstration's path; at ``policy_hz`` a perfect policy returns the
    demonstrated orientation ``lead`` seconds ahead (the label of that lead), and the law
    (``omega = clip(K e)``, tool frame, per-axis dead band) turns the tool at ``control_hz``.

    Parameters
    ----------
    demos : Demonstrations
        With ``time_s``.
    episodes : list of int
    leads_s : iterable of float
    gain, dead_band_rad, caps
        The orientation law's settings (:func:`hitl_study.control.shared.orientation_law`).
    control_hz, policy_hz : float

    Returns
    -------
    dict
        ``"<lead>"`` -> :func:`error_figures` of the angle between the tool and the demonstrated
        orientation at every control tick of the episodes.
    """
    from scipy.spatial.transform import Rotation, Slerp

    from hitl_study.control.shared import orientation_law

    quats = np.asarray(demos.array(K.EE_QUATERNION)[:], dtype=np.float64)
    times = np.asarray(demos.array(K.TIME_S)[:], dtype=np.float64)
    period = max(1, round(control_hz / policy_hz))
    out = {}
    for lead in leads_s:
        errs = []
        for e in episodes:
            span = demos.episode_slice(e)
            t_ep = times[span]
            demo = Slerp(t_ep, Rotation.from_quat(quats[span]))
            ticks = np.arange(t_ep[0], t_ep[-1], 1.0 / control_hz)
            truth = demo(ticks).as_matrix()
            labels = demo(np.minimum(ticks + lead, t_ep[-1])).as_matrix()
            current, target = truth[0], labels[0]
            for k in range(len(ticks)):
                if k % period == 0:
                    target = labels[k]
                errs.append(geodesic_angle_deg(current, truth[k]))
                omega = orientation_law(current, target, gain, dead_band_rad, caps)
                current = current @ Rotation.from_rotvec(omega / control_hz).as_matrix()
        out[f"{lead:g}"] = error_figures(np.asarray(errs))
    return out
