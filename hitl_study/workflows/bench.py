"""Speed of whole simulated trials: a participant, a controller and the scene, side by side.

The real-time factor of a trial is simulated seconds per wall-clock second, the policy's
queries, renders and the participant's decisions included: what a pilot study's run time
depends on. HITL-D is measured at the thesis' 3 Hz (the default) and at 10 Hz, beside Cartesian.
"""

from __future__ import annotations

import time

from hitl_study.errors import UserInputError

TASK = "screwdriver"
#: The goals on 2 cores: HITL-D at 3 Hz at least 3x real time, Cartesian at least 15x; a stage-2
#: trial (water or beans as spheres, docs/stage2_tasks.md) at least 3x with Cartesian.
GOALS = {"hitl_d_3hz": 3.0, "cartesian": 15.0, "stage2_pour_cartesian": 3.0,
         "stage2_scoop_cartesian": 3.0}


def trial_speed(controller: str, params: dict, seconds: float, task: str = TASK) -> dict:
    """Real-time factor of ``seconds`` of one simulated participant's trial.

    Returns
    -------
    dict
        ``controller``, ``params``, ``simulated_s``, ``wall_s``, ``real_time_factor``; the
        scene is built and the checkpoint loaded before the clock starts.
    """
    from hitl_study.operators.params import draw_participant, participant_seed
    from hitl_study.operators.participant import SimulatedParticipant
    from hitl_study.study.protocol import MethodSpec, TaskSpec
    from hitl_study.workflows.sim_apparatus import SimApparatus

    pseed = participant_seed(0, "B001")
    source = SimulatedParticipant(draw_participant(pseed), seed=pseed, control_hz=30.0)
    apparatus = SimApparatus(source, control_hz=30.0)
    try:
        apparatus.begin_block(MethodSpec(controller=controller, params=params), TaskSpec(task=task))
        apparatus.start_trial(1, 0)
        ticks = int(round(seconds * apparatus.control_hz))
        start = time.perf_counter()
        for _ in range(ticks):
            report = apparatus.tick()
            if report.success or report.required_reset or report.requested_reset:
                apparatus.reset_trial("bench")
        wall = time.perf_counter() - start
    finally:
        apparatus.close()
    return {"controller": controller, "params": params, "task": task, "simulated_s": seconds,
            "wall_s": round(wall, 3), "real_time_factor": round(seconds / wall, 2)}


def run_benchmarks(quick: bool = False, repeats: int | None = None) -> dict:
    """HITL-D at 3 Hz and 10 Hz and Cartesian on the same trial, in interleaved rounds, and
    Cartesian on the stage-2 pour and scoop (their particles are most of their cost).

    Each case runs ``repeats`` times (3; 1 with ``quick``), one round of all cases after another,
    so that a machine whose speed drifts (a shared or throttled CPU) slows every case alike; a
    case's ``real_time_factor`` is the median of its rounds, ``rounds`` lists them all. A missing
    HITL-D checkpoint leaves its figures out with the reason (``hitl-study train-all`` makes
    them).
    """
    seconds = 10.0 if quick else 30.0
    repeats = repeats or (1 if quick else 3)
    cases = {"cartesian": ("cartesian", {}, TASK), "hitl_d_3hz": ("hitl_d", {"policy_hz": 3.0}, TASK),
             "hitl_d_10hz": ("hitl_d", {"policy_hz": 10.0}, TASK),
             "stage2_pour_cartesian": ("cartesian", {}, "pour"),
             "stage2_scoop_cartesian": ("cartesian", {}, "scoop")}
    runs: dict[str, list[dict]] = {name: [] for name in cases}
    skipped: dict[str, dict] = {}
    for _ in range(repeats):
        for name, (controller, params, task) in cases.items():
            if name in skipped:
                continue
            try:
                runs[name].append(trial_speed(controller, params, seconds, task))
            except UserInputError as exc:
                skipped[name] = {"skipped": exc.one_line()}
    out: dict = {"task": TASK, "goals_real_time_factor": GOALS, "repeats": repeats}
    for name in cases:
        out[name] = skipped.get(name) or _median_run(runs[name])
    return out


def _median_run(runs: list[dict]) -> dict:
    """The run of median real-time factor, with every round's factor beside it."""
    factors = [r["real_time_factor"] for r in runs]
    middle = sorted(runs, key=lambda r: r["real_time_factor"])[(len(runs) - 1) // 2]
    return {**middle, "rounds": factors}


__all__ = ["GOALS", "run_benchmarks", "trial_speed"]
