"""The last stage of an experiment: one evaluation trial, with its orientation diagnostics.

The evaluator is one simulated participant (an expert draw by default: the thesis' author
evaluated the policies himself) who translates, while the trained policy orients; every policy
meets it on the same layouts. While the trial runs, :class:`OrientationProbe` compares each new
policy query with the orientation of the plan phase the evaluator is working on.
"""

from __future__ import annotations

import math
import time

import numpy as np

from hitl_study import constants as C
from hitl_study import quaternions as Q

#: ``failure_reason`` of a trial that ran out of time without a required reset.
TIMEOUT = "timeout"


class OrientationProbe:
    """``on_tick`` of :func:`~hitl_study.workflows.validate.participant_trial`: the error of each
    policy query against the plan's orientation.

    A query is a new target of the shared controller (held targets are the same array). Its
    error is the geodesic angle between the predicted orientation and the phase's target
    orientation nearest to it (a symmetric grasp: any of the equally good targets,
    :meth:`~hitl_study.types.Phase.nearest_target_quaternion`); NaN where the phase accepts any
    orientation. The phase is the evaluator's own (``current_phase``, named ``name:object``), and
    its index the order in which the evaluator reached it in this trial (0 first; -1: none).

    Attributes
    ----------
    queries : list of dict
        ``query``, ``t_s``, ``phase``, ``phase_index``, ``error_deg``
        (:data:`~hitl_study.constants.QUERY_COLUMNS` but ``trial_id`` and ``progress``).
    reasons : list of str
        The required resets, in order (the task's reasons: ``spilled``, ``dropped`` ...).
    """

    def __init__(self, control_hz: float) -> None:
        self.control_hz = control_hz
        self.ticks = 0
        self.queries: list[dict] = []
        self.reasons: list[str] = []
        self._last = None
        self._order: dict[str, int] = {}

    def __call__(self, apparatus, report) -> None:  # noqa: ANN001 - SimApparatus, Tick
        self.ticks += 1
        if report.required_reset:
            self.reasons.append(str(report.required_reset))
        target = apparatus.controller.current_target
        if target is None or target is self._last:
            return
        self._last = target
        phase = apparatus.source.current_phase()
        label = None if phase is None else f"{phase.name}:{phase.object}"
        # a task's plan drops the phases already done, so a phase's place in it changes: number
        # the phases in the order the evaluator reached them instead
        index = -1 if label is None else self._order.setdefault(label, len(self._order))
        self.queries.append({C.QUERY: len(self.queries), C.T_S: self.ticks / self.control_hz,
                             C.PHASE: label, C.PHASE_INDEX: index,
                             C.ERROR_DEG: plan_error_deg(target, phase)})


def plan_error_deg(target: np.ndarray, phase) -> float:  # noqa: ANN001 - Phase or None
    """Angle (degrees) between a predicted orientation (3x3) and ``phase``'s nearest target.

    NaN when there is no phase or it accepts any orientation.
    """
    from scipy.spatial.transform import Rotation

    if phase is None:
        return math.nan
    predicted = Q.normalized(Rotation.from_matrix(np.asarray(target, dtype=float)).as_quat())
    wanted = phase.nearest_target_quaternion(predicted)
    if wanted is None:
        return math.nan
    return math.degrees(Q.magnitude(Q.compose(Q.conjugate(predicted), wanted)))


def _summary(errors: list[float]) -> dict:
    """Mean, median and max of the finite query errors (None where there is none)."""
    finite = np.asarray([e for e in errors if np.isfinite(e)], dtype=float)
    if finite.size == 0:
        return {C.ORIENT_MEAN_DEG: None, C.ORIENT_MEDIAN_DEG: None, C.ORIENT_MAX_DEG: None}
    return {C.ORIENT_MEAN_DEG: float(finite.mean()), C.ORIENT_MEDIAN_DEG: float(np.median(finite)),
            C.ORIENT_MAX_DEG: float(finite.max())}


def evaluate_unit(trial_id: str, policy_id: str, method: str, n_demos: int, train_task: str,
                  task: str, task_params: dict, variant: str | None, region: str,
                  layout_seed: int, checkpoint: str, evaluator: dict) -> dict:
    """One evaluation trial of a trained policy; returns its row and its queries.

    Parameters
    ----------
    trial_id, policy_id : str
        The job's ids (:mod:`hitl_study.experiments.jobs`).
    method : str
        The policy's shared-control method (``hitl_d``, ``hitl_hgd``).
    n_demos : int
    train_task : str
        Key of the task the policy was trained on.
    task, task_params : str, dict
        The task evaluated (the object-invariance block changes ``task_params``).
    variant : str, optional
        The variant's value (object invariance), else None.
    region, layout_seed : str, int
        The layout.
    checkpoint : str
        The policy file.
    evaluator : dict
        :class:`~hitl_study.experiments.spec.Evaluator` as a dict.

    Returns
    -------
    dict
        ``row`` (:data:`~hitl_study.constants.EXPERIMENT_TRIAL_COLUMNS` but ``finished_at``) and
        ``queries`` (:data:`~hitl_study.constants.QUERY_COLUMNS` but ``trial_id``).
    """
    from hitl_study.operators.params import draw_participant, participant_seed
    from hitl_study.workflows.validate import participant_trial

    start = time.perf_counter()
    seed = participant_seed(evaluator["seed"], "evaluator")
    probe = OrientationProbe(evaluator["control_hz"])
    result = participant_trial(
        task, method, draw_participant(seed, expert=evaluator["expert"]), seed,
        timeout_s=evaluator["timeout_s"], control_hz=evaluator["control_hz"],
        layout_seed=layout_seed, region=region, task_params=task_params,
        params={"checkpoint": checkpoint, "policy_hz": evaluator["policy_hz"]},
        familiarization_s=evaluator["familiarization_s"], on_tick=probe)
    end_s = max(probe.ticks / evaluator["control_hz"], 1e-9)
    queries = [{**q, C.PROGRESS: q[C.T_S] / end_s} for q in probe.queries]
    reason = None if result["success"] else (probe.reasons[-1] if probe.reasons else TIMEOUT)
    row = {C.TRIAL_ID: trial_id, C.POLICY_ID: policy_id, C.METHOD: method, C.N_DEMOS: n_demos,
           C.TRAIN_TASK: train_task, C.TASK: task, C.TASK_PARAMS: task_params, C.VARIANT: variant,
           C.REGION: region, C.LAYOUT_SEED: layout_seed, C.SUCCESS: bool(result["success"]),
           C.COMPLETION_TIME_S: float(result["time_s"]), C.FAILURE_REASON: reason,
           C.RESETS_REQUIRED: result["resets_required"],
           C.RESETS_REQUESTED: result["resets_requested"], C.MODE_SWITCHES: result["switches"],
           C.QUERIES: len(queries), **_summary([q[C.ERROR_DEG] for q in queries]),
           C.WALL_S: round(time.perf_counter() - start, 3)}
    return {"row": row, "queries": queries}


__all__ = ["TIMEOUT", "OrientationProbe", "evaluate_unit", "plan_error_deg"]
