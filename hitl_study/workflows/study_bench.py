"""Speed of a whole simulated study, with readings of the machine's speed around it.

Bench section ``study`` (opt-in: ``hitl-study bench --only study``): issue #15's case, the
stage-1 protocol with 12 simulated participants on 2 local workers (goal: 20 min wall on 2
cores), run into a scratch store that is removed afterwards. Readings of the machine's speed
are taken before and after it (:func:`machine_readings`: a pure Python loop, PyBullet's step of
the bare arm, a short Cartesian trial), so that runs on different machines (or one machine on
different days) can be compared. docs/simulation.md ("A full simulated study") has the figures
measured so far.
"""

from __future__ import annotations

import resource
import statistics
import time
from pathlib import Path

from hitl_study.atomic import scratch_dir
from hitl_study.errors import UserInputError
from hitl_study.types import SessionStatus

ROOT = Path(__file__).resolve().parents[2]
PROTOCOL = ROOT / "protocols" / "hitl_d_user_study.yaml"
PARTICIPANTS, JOBS = 12, 2
GOAL_WALL_S = 20 * 60.0
#: The scratch store's folder name in ``$TMPDIR``, before the process id (atomic.scratch_dir).
SCRATCH_PREFIX = "hitl_study_bench_"


def _cpu_s() -> float:
    """User + system CPU seconds of this process and of its children that have ended."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def python_loop_s(additions: int = 10_000_000, repeats: int = 3) -> float:
    """Median seconds of a pure-Python loop of ``additions`` additions (the interpreter's speed)."""
    times = []
    for _ in range(repeats):
        start, total = time.perf_counter(), 0
        for i in range(additions):
            total += i
        times.append(time.perf_counter() - start)
    return round(statistics.median(times), 3)


def arm_physics_us(seconds: float = 10.0) -> float:
    """Microseconds per physics sub-step of the table and the arm alone over ``seconds`` of
    simulated time, after 1 s of settling.

    The part of every tick that no controller or participant changes (docs/simulation.md,
    "Where a session's time goes").
    """
    from hitl_study.sim.world import World

    world = World()
    try:
        world.settle(1.0)
        start = time.perf_counter()
        world.settle(seconds)  # sub-steps and nothing else, the robot holding still
        substeps = int(seconds * world.physics_hz)  # as many as settle takes
        return round((time.perf_counter() - start) / substeps * 1e6, 1)
    finally:
        world.close()


def machine_readings() -> dict:
    """The machine's speed now: the Python loop, the bare arm's sub-step and a 10 s Cartesian
    trial of the bench's simulated participant (``trials`` section's case, real-time factor).

    The study bench takes them before and after the study: on a shared machine the speed drifts
    within a run (docs/simulation.md, "A full simulated study").
    """
    from hitl_study.workflows.bench import trial_speed

    return {"python_loop_10m_additions_s": python_loop_s(),
            "arm_physics_us_per_substep": arm_physics_us(),
            "cartesian_10s_real_time_factor":
                trial_speed("cartesian", {}, 10.0)["real_time_factor"]}


def study_speed(protocol: str | Path, participants: int, jobs: int, seed: int = 0) -> dict:
    """Simulate ``participants`` sessions of ``protocol`` on ``jobs`` local workers and time them.

    Returns
    -------
    dict
        ``protocol``, ``participants``, ``jobs``, ``wall_s``, ``cpu_s`` (this process and its
        workers), ``cpu_share`` (CPU seconds per wall second), ``sessions_completed``,
        ``session_wall_s`` (min, median, max), ``trials``, ``solved_share``,
        ``simulated_trial_s`` (the trials' completion times summed) and
        ``simulated_trial_s_per_cpu_s`` (familiarization not counted); the scratch store is
        removed.
    """
    from hitl_study import constants as C
    from hitl_study.study.export import trials_table
    from hitl_study.study.preflight import validate_protocol
    from hitl_study.study.store import Store
    from hitl_study.workflows.checkpoints import PolicyCheckpoints
    from hitl_study.workflows.simulation import simulate_study

    validate_protocol(protocol, checkpoints=PolicyCheckpoints())  # a missing checkpoint: now
    with scratch_dir(SCRATCH_PREFIX) as scratch:
        cpu0, start = _cpu_s(), time.perf_counter()
        sessions = simulate_study(protocol, scratch / "data", participants, seed=seed, jobs=jobs,
                                  show_progress=True)
        wall, cpu = time.perf_counter() - start, _cpu_s() - cpu0
        with Store.existing(scratch / "data") as store:
            trials = trials_table(store)
    lengths = sorted(s.seconds for s in sessions)
    simulated = float(trials[C.COMPLETION_TIME_S].sum())
    return {"protocol": str(protocol), "participants": participants, "jobs": jobs,
            "wall_s": round(wall, 1), "cpu_s": round(cpu, 1), "cpu_share": round(cpu / wall, 2),
            "sessions_completed": sum(s.status == SessionStatus.COMPLETED for s in sessions),
            "session_wall_s": [round(lengths[0], 1), round(statistics.median(lengths), 1),
                               round(lengths[-1], 1)],
            "trials": len(trials), "solved_share": round(float(trials[C.SUCCESS].mean()), 3),
            "simulated_trial_s": round(simulated, 1),
            "simulated_trial_s_per_cpu_s": round(simulated / cpu, 2)}


def run_benchmarks(quick: bool = False, protocol: str | Path = PROTOCOL) -> dict:
    """Issue #15's full study (12 participants, 2 workers) between two sets of machine readings
    (``machine.before`` and ``machine.after``; only ``before`` when the study cannot run).

    ``quick``: 1 participant on 1 worker, a smoke run with no goal to meet. A protocol that
    cannot run (a HITL-D checkpoint missing: ``hitl-study train-all`` makes them) leaves the study
    out, saying why.
    """
    participants, jobs = (1, 1) if quick else (PARTICIPANTS, JOBS)
    out: dict = {"machine": {"before": machine_readings()}}
    try:
        study = study_speed(protocol, participants, jobs)
    except UserInputError as exc:
        out["study"] = {"skipped": exc.one_line()}
        return out
    out["machine"]["after"] = machine_readings()
    out["study"] = study
    if not quick:
        out.update(goal_wall_s=GOAL_WALL_S, goal_met=study["wall_s"] <= GOAL_WALL_S)
    return out


__all__ = ["GOAL_WALL_S", "arm_physics_us", "machine_readings", "python_loop_s", "run_benchmarks",
           "study_speed"]
