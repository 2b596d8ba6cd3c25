"""The scripted demonstrator on the stage-2 tasks: success on the in-distribution layouts, and the
headless real-time factor (``hitl-study bench --only demos``; docs/stage2_tasks.md has the figures).

Each layout is one :func:`~hitl_study.operators.demonstrator.record_episode` (pass 1 of
``record-demos``: no camera), layout seed = demonstrator seed, as ``record-demos`` tries them.
"""

from __future__ import annotations

import time

from rich.progress import Progress

from hitl_study.operators.demonstrator import record_episode
from hitl_study.sim.scene import TaskScene
from hitl_study.sim.tasks.pick_place import OBJECTS_NAMES

#: (task, task_params) of every stage-2 task and variant this section measures
STAGE2_CASES: tuple[tuple[str, dict], ...] = (
    ("pour", {}), ("scoop", {}), ("recycle", {}),
    *(("pick_place", {"objects": name}) for name in OBJECTS_NAMES))
SUCCESS_GOAL = 0.9  # the demonstrator must solve at least this share of the layouts
REAL_TIME_GOAL = 3.0


def demonstrator_runs(task: str, task_params: dict, seeds, region: str = "id",
                      progress: Progress | None = None) -> list[dict]:
    """One demonstrated episode per layout seed.

    Parameters
    ----------
    task : str
    task_params : dict
        ``{"objects": "tape_box"}`` for a ``pick_place`` variant.
    seeds : iterable of int
        Layout (and demonstrator) seeds.
    region : {"id", "ood"}
    progress : rich Progress, optional
        Advanced once per episode.

    Returns
    -------
    list of dict
        Per seed: seed, success, required_reset (None, a reset reason, "requested" or "timeout"),
        sim_s (simulated episode time), wall_s, cpu_s (this process's CPU time: less sensitive than
        wall time to other jobs on a shared machine).
    """
    seeds = list(seeds)
    label = ", ".join([task, *(f"{k}={v}" for k, v in task_params.items())])
    job = progress.add_task(label, total=len(seeds)) if progress is not None else None
    rows = []
    with TaskScene(task, seed=seeds[0], region=region, task_params=task_params) as scene:
        for seed in seeds:
            start, cpu_start = time.perf_counter(), time.process_time()
            episode = record_episode(scene, seed)
            wall, cpu = time.perf_counter() - start, time.process_time() - cpu_start
            reason = episode.required_reset or (None if episode.success else "timeout")
            rows.append({"seed": seed, "success": episode.success, "required_reset": reason,
                         "sim_s": round(episode.time_s, 2), "wall_s": round(wall, 3),
                         "cpu_s": round(cpu, 3)})
            if progress is not None:
                progress.advance(job)
    return rows


def summarize(rows: list[dict]) -> dict:
    """Success rate and real-time factor (simulated s / wall s, all episodes together) of runs.

    Returns
    -------
    dict
        episodes, successes, success_rate, failed (seed -> reason), sim_s, wall_s, cpu_s,
        real_time_factor (on wall time: the goal's), real_time_factor_cpu, meets_success_goal,
        meets_real_time_goal.
    """
    sim, wall = sum(r["sim_s"] for r in rows), sum(r["wall_s"] for r in rows)
    cpu = sum(r.get("cpu_s", r["wall_s"]) for r in rows)
    successes = sum(r["success"] for r in rows)
    rate = successes / len(rows)
    factor = sim / wall
    return {"episodes": len(rows), "successes": successes, "success_rate": round(rate, 3),
            "failed": {str(r["seed"]): r["required_reset"] for r in rows if not r["success"]},
            "sim_s": round(sim, 1), "wall_s": round(wall, 1), "cpu_s": round(cpu, 1),
            "real_time_factor": round(factor, 2), "real_time_factor_cpu": round(sim / cpu, 2),
            "meets_success_goal": rate >= SUCCESS_GOAL, "meets_real_time_goal": factor >= REAL_TIME_GOAL}


def run_benchmarks(quick: bool = False) -> dict:
    """Every stage-2 task and variant on in-distribution layouts 0..9 (0..2 when ``quick``).

    Returns
    -------
    dict
        ``"<task>"`` or ``"<task>:<objects>"`` -> :func:`summarize` plus ``runs`` (the rows of
        :func:`demonstrator_runs`).
    """
    seeds = range(3 if quick else 10)
    out = {}
    with Progress() as progress:
        for task, params in STAGE2_CASES:
            rows = demonstrator_runs(task, params, seeds, progress=progress)
            key = ":".join([task, *params.values()])
            out[key] = {**summarize(rows), "runs": rows}
    return out
