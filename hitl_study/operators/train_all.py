"""``hitl-study train-all``: demonstrations + fast policies for every (method, task) a protocol needs.

Per (method, task): record ``episodes`` training episodes plus one held-out episode with the
scripted demonstrator (:func:`~hitl_study.operators.recording.record_demonstrations`), train the
method's ``fast`` preset on the training episodes, and measure the median orientation error on
the held-out episode's frames. Checkpoints go to ``<out>/<method>_<task>.pt`` (the names the
``hitl_d`` / ``hitl_hgd`` controllers look for), demonstrations to ``<out>/demos/``, and a JSON
summary to ``<out>/summary.json``.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from hitl_study.errors import UserInputError
from hitl_study.operators.recording import DEFAULT_FRAMES, record_demonstrations

STAGE1_TASKS = ("unstack", "screwdriver", "shape_match")
# the scripted demonstrator rarely finishes unstack; more tries cost ~10 s each
ATTEMPTS_PER_EPISODE = 2
SUMMARY_FILE = "summary.json"


def held_out_error_deg(checkpoint: Path, demos_path: Path, episodes: list[int]) -> dict:
    """Orientation error of a checkpoint on demonstration frames.

    Returns
    -------
    dict
        ``median_deg``, ``p90_deg``, ``frames``.
    """
    from hitl_study.policy import keys as K
    from hitl_study.policy.checkpoint import load_policy
    from hitl_study.policy.dataset import load_demonstrations
    from hitl_study.policy.modeling import action_to_matrix
    from hitl_study.policy.observations import build_training_set
    from hitl_study.policy.rotations import geodesic_angle_deg

    policy = load_policy(checkpoint)
    data = build_training_set(policy.config, load_demonstrations(demos_path), episodes=episodes,
                              show_progress=False)
    preds = [policy.predict_batch({K.OBS_POINT_CLOUD: data[K.OBS_POINT_CLOUD][i:i + 64],
                                   K.OBS_STATE: data[K.OBS_STATE][i:i + 64]})
             for i in range(0, len(data[K.ACTION]), 64)]
    err = geodesic_angle_deg(np.concatenate(preds), action_to_matrix(policy.config.method, data[K.ACTION]))
    return {"median_deg": round(float(np.median(err)), 2), "p90_deg": round(float(np.percentile(err, 90)), 2),
            "frames": int(len(err))}


def train_all(out: str | Path = "policies", *, methods: tuple[str, ...] = ("hitl_d",),
              tasks: tuple[str, ...] = STAGE1_TASKS, episodes: int = 3, held_out: bool = True,
              steps: int = 700, time_budget_s: float | None = 170.0, frames: int | None = None,
              seed: int = 0, force: bool = False, threads: int = 2, overrides: dict | None = None,
              show_progress: bool = True, log: Callable[[str], None] = print) -> dict:
    """Record demonstrations and train one fast policy per (method, task).

    Parameters
    ----------
    out : str or Path
        Output folder (checkpoints, ``demos/``, ``summary.json``).
    methods : tuple of str
        ``hitl_d`` and / or ``hitl_hgd``.
    tasks : tuple of str
    episodes : int
        Training episodes per task. Up to ``2 x`` (episodes + held-out) seeds are tried; when
        fewer succeed, the longest failed attempts fill up (the summary says which).
    held_out : bool
        Record one more episode and report the error on it.
    steps : int
        Optimiser steps (the cosine schedule's length).
    time_budget_s : float, optional
        Wall-clock cap of each training run (stops early and checkpoints).
    frames : int, optional
        Stored frames per episode (default 256 HITL-D, 1024 HGD).
    seed : int
        First demonstration seed.
    force : bool
        Retrain (and re-record) policies that exist.
    threads : int
        torch threads for training.
    overrides : dict, optional
        ``dataclasses.replace`` keyword arguments on the fast preset (tests use tiny sizes).
    show_progress : bool
    log : callable
        Receives one line per finished stage.

    Returns
    -------
    dict
        The summary: ``"<method>_<task>"`` -> ``episodes``, ``frames``, ``steps``, ``record_s``,
        ``train_s``, ``final_loss``, ``held_out`` (error dict or None), ``checkpoint``; plus
        ``total_s``. Written to ``<out>/summary.json`` (merged with earlier runs).
    """
    import torch

    from hitl_study.policy.presets import make_config
    from hitl_study.policy.training import train

    out = Path(out)
    unknown = [m for m in methods if m not in DEFAULT_FRAMES]
    if unknown:
        raise UserInputError(f"--methods {unknown}: expected {', '.join(DEFAULT_FRAMES)}")
    summary_path = out / SUMMARY_FILE
    summary = json.loads(summary_path.read_text()) if summary_path.is_file() else {}
    torch.set_num_threads(threads)
    start = time.perf_counter()
    for method in methods:
        for task in tasks:
            name = f"{method}_{task}"
            checkpoint = out / f"{name}.pt"
            if checkpoint.is_file() and not force:
                log(f"{name}: {checkpoint} exists, skipped (--force retrains)")
                continue
            n_frames = frames or DEFAULT_FRAMES[method]
            demos = out / "demos" / f"{name}.zarr"
            t0 = time.perf_counter()
            wanted = episodes + int(held_out)
            rec = record_demonstrations(task, demos, wanted, seed=seed, frames=n_frames,
                                        max_attempts=ATTEMPTS_PER_EPISODE * wanted, keep_failed=True,
                                        overwrite=True, show_progress=show_progress)
            record_s = time.perf_counter() - t0
            failed_kept = [e.seed for e in rec.episodes if not e.success]
            log(f"{name}: recorded {len(rec.episodes)} episodes (seeds {[e.seed for e in rec.episodes]}, "
                f"{len(rec.rejected)} failed attempts) in {record_s:.1f} s"
                + (f"; too few successes: used the failed attempts {failed_kept} up to their "
                   "first reset" if failed_kept else ""))
            config = make_config(method, "fast")
            if overrides:
                config = dataclasses.replace(config, **overrides)
            t0 = time.perf_counter()
            result = train(config, demos, checkpoint, steps=steps, seed=seed, episodes=list(range(episodes)),
                           time_budget_s=time_budget_s, show_progress=show_progress)
            train_s = time.perf_counter() - t0
            log(f"{name}: trained {result.steps} steps on {result.frames} frames in {train_s:.1f} s, "
                f"final loss {result.final_loss:.4f}")
            error = held_out_error_deg(checkpoint, demos, [episodes]) if held_out else None
            if error is not None:
                log(f"{name}: held-out median orientation error {error['median_deg']} deg "
                    f"({error['frames']} frames)")
            summary[name] = {
                "method": method, "task": task, "episodes": episodes, "held_out_episodes": int(held_out),
                "seeds": [e.seed for e in rec.episodes], "rejected_seeds": rec.rejected,
                "failed_episodes_used": failed_kept,
                "frames": result.frames, "steps": result.steps, "record_s": round(record_s, 1),
                "train_s": round(train_s, 1), "final_loss": round(float(result.final_loss), 5),
                "held_out": error, "checkpoint": str(checkpoint),
                "checkpoint_mb": round(checkpoint.stat().st_size / 1e6, 2),
            }
            out.mkdir(parents=True, exist_ok=True)
            summary_path.write_text(json.dumps(summary, indent=2))
    summary["total_s"] = round(time.perf_counter() - start, 1)
    out.mkdir(parents=True, exist_ok=True)
    summary_path.write_text(json.dumps(summary, indent=2))
    log(f"train-all: {summary['total_s']} s in all; summary in {summary_path}")
    return summary
