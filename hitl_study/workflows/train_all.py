"""``hitl-study train-all``: demonstrations + fast policies for every (method, task) a protocol needs.

Per (method, task), with the scripted demonstrator
(:func:`~hitl_study.workflows.recording.record_demonstrations`):

* training episodes on the study layout (layout seed 0, every study trial's), one per
  demonstrator seed ``seed, seed + 1, ...``, plus one episode per extra layout (``extra_layouts``);
* two held-out episodes: the study layout by another expert draw (demonstrator seed
  ``HELD_OUT_SEED``), and another layout (``held_out_layout``);
* train the method's ``fast`` preset on the training episodes, then measure the median orientation
  error on each held-out episode, split by the targets' distance from the Euler seam, and the
  points per object of the observations.

Checkpoints go to ``<out>/<method>_<task>.pt`` (the names the ``hitl_d`` / ``hitl_hgd`` controllers
look for), demonstrations to ``<out>/demos/``, and a JSON summary to ``<out>/summary.json``.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from hitl_study.atomic import write_json_atomic
from hitl_study.errors import UserInputError
from hitl_study.workflows.recording import DEFAULT_FRAMES, RECORD_CAMERA, record_demonstrations

STAGE1_TASKS = ("unstack", "screwdriver", "shape_match")
STUDY_LAYOUT = 0
HELD_OUT_SEED = 100  # demonstrator seed of the held-out draw (training draws are 0, 1, 2, ...)
HELD_OUT_LAYOUT = 1
# the scripted demonstrator does not always finish unstack; more tries cost ~10 s each
ATTEMPTS_PER_EPISODE = 2
SUMMARY_FILE = "summary.json"
# ~0.22 s per fast HITL-D step at batch 32 on one thread here: 700 steps (the cosine schedule's
# length) fit the 170 s budget, and three tasks with recording fit 15 minutes
DEFAULT_STEPS = 700
# stored frames per episode for both methods (the thesis subsampled HGD demonstrations to 1024):
# 1024 renders per episode would make recording alone take ~12 minutes for the three tasks here
TRAIN_ALL_FRAMES = 256
DEFAULT_BUDGET_S = 170.0
HELD_OUT_NAMES = ("study_layout_other_draw", "other_layout")


def held_out_figures(checkpoint: Path, demos_path: Path, episodes: list[int]) -> dict:
    """Errors of a checkpoint on held-out episodes, its seam split and points per object.

    Parameters
    ----------
    checkpoint : Path
    demos_path : Path
        The held-out dataset.
    episodes : list of int
        Its episodes, in :data:`HELD_OUT_NAMES` order.

    Returns
    -------
    dict
        Per held-out name :func:`~hitl_study.policy.evaluation.error_figures` with its
        ``seam_split``; ``policy_seam_distance_min_deg`` (both episodes' targets in the policy's
        convention); and, for HITL-D, ``points_per_object`` (the study-layout episode).
    """
    from hitl_study.policy.checkpoint import load_policy
    from hitl_study.policy.dataset import load_demonstrations
    from hitl_study.policy.evaluation import (
        error_figures,
        frame_errors,
        points_per_prompt,
        policy_seam_distance_deg,
        seam_split,
    )

    policy = load_policy(checkpoint)
    demos = load_demonstrations(demos_path)
    out: dict = {}
    targets = []
    for name, episode in zip(HELD_OUT_NAMES, episodes):
        err, tgt = frame_errors(policy, demos, [episode])
        out[name] = {**error_figures(err), "seam_split": seam_split(err, tgt)}
        targets.append(tgt)
    out["policy_seam_distance_min_deg"] = policy_seam_distance_deg(policy.config, np.concatenate(targets))
    if policy.config.euler_action:
        out["points_per_object"] = points_per_prompt(policy.config, demos, episodes[:1])
    return out


def _record(task: str, path: Path, layouts: list[int], seed: int, frames: int, camera, show_progress: bool):
    start = time.perf_counter()
    rec = record_demonstrations(task, path, len(layouts), seed=seed, frames=frames, layouts=layouts,
                                camera=camera, max_attempts=ATTEMPTS_PER_EPISODE * len(layouts),
                                keep_failed=True, overwrite=True, show_progress=show_progress)
    return rec, time.perf_counter() - start


def _episodes_note(rec) -> list[dict]:
    return [{"layout": e.seed, "demonstrator_seed": e.demonstrator_seed, "ticks": e.ticks,
             "success": e.success} for e in rec.episodes]


def train_one(method: str, task: str, out: Path, *, episodes: int, extra_layouts: tuple[int, ...],
              held_out: bool, steps: int, time_budget_s: float | None, frames: int | None, seed: int,
              overrides: dict | None, show_progress: bool, log: Callable[[str], None]) -> dict:
    """Record, train and measure one (method, task); returns its summary entry (see :func:`train_all`)."""
    from hitl_study.policy.presets import make_config
    from hitl_study.policy.training import train

    name = f"{method}_{task}"
    checkpoint = out / f"{name}.pt"
    config = make_config(method, "fast")
    if overrides:
        config = dataclasses.replace(config, **overrides)
    camera = RECORD_CAMERA if config.camera_size is None else dataclasses.replace(
        RECORD_CAMERA, width=config.camera_size[0], height=config.camera_size[1])
    n_frames = frames or TRAIN_ALL_FRAMES
    layouts = [STUDY_LAYOUT] * episodes + list(extra_layouts)
    demos = out / "demos" / f"{name}.zarr"
    rec, record_s = _record(task, demos, layouts, seed, n_frames, camera, show_progress)
    log(f"{name}: recorded {len(rec.episodes)} training episodes {_episodes_note(rec)} in {record_s:.1f} s")
    held, held_s = None, 0.0
    if held_out:
        held_path = out / "demos" / f"{name}_held_out.zarr"
        held, held_s = _record(task, held_path, [STUDY_LAYOUT, HELD_OUT_LAYOUT], HELD_OUT_SEED, n_frames,
                               camera, show_progress)
        log(f"{name}: recorded held-out episodes {_episodes_note(held)} in {held_s:.1f} s")
    t0 = time.perf_counter()
    result = train(config, demos, checkpoint, steps=steps, seed=seed, time_budget_s=time_budget_s,
                   show_progress=show_progress)
    train_s = time.perf_counter() - t0
    log(f"{name}: trained {result.steps} steps on {result.frames} frames in {train_s:.1f} s, "
        f"final loss {result.final_loss:.4f}")
    t0 = time.perf_counter()
    figures = held_out_figures(checkpoint, held_path, [0, 1]) if held is not None else None
    eval_s = time.perf_counter() - t0
    if figures is not None:
        log(f"{name}: held-out median error {figures[HELD_OUT_NAMES[0]]['median_deg']} deg (study layout, "
            f"other draw), {figures[HELD_OUT_NAMES[1]]['median_deg']} deg (layout {HELD_OUT_LAYOUT})")
    return {
        "method": method, "task": task, "train_episodes": _episodes_note(rec),
        "held_out_episodes": _episodes_note(held) if held is not None else [],
        "rejected_attempts": rec.rejected, "frames": result.frames, "steps": result.steps,
        "record_s": round(record_s + held_s, 1), "train_s": round(train_s, 1), "eval_s": round(eval_s, 1),
        "policy_s": round(record_s + held_s + train_s + eval_s, 1),
        "final_loss": round(float(result.final_loss), 5), "held_out": figures,
        "label_lead_s": config.label_lead_s, "checkpoint": str(checkpoint),
        "checkpoint_mb": round(checkpoint.stat().st_size / 1e6, 2),
    }


def _check_choices(methods: tuple[str, ...], episodes: int) -> None:
    """Refuse, as one line, an unknown method or fewer than one episode."""
    unknown = [m for m in methods if m not in DEFAULT_FRAMES]
    if unknown:
        raise UserInputError(f"--methods {unknown}: expected {', '.join(DEFAULT_FRAMES)}")
    if episodes < 1:
        raise UserInputError(f"--episodes {episodes}: expected >= 1")


def _earlier_summary(out: Path) -> tuple[Path, dict]:
    """``<out>/summary.json`` and what earlier runs wrote to it (empty where there is none)."""
    summary_path = out / SUMMARY_FILE
    return summary_path, json.loads(summary_path.read_text()) if summary_path.is_file() else {}


def _use_torch_threads(threads: int) -> None:
    """Train on ``threads`` torch threads."""
    import torch  # here, not at the top: importing this module loads no torch

    torch.set_num_threads(threads)


def _train_missing(train_pair: Callable[[str, str], dict], out: Path, methods: tuple[str, ...],
                   tasks: tuple[str, ...], force: bool, summary: dict, summary_path: Path,
                   log: Callable[[str], None]) -> float:
    """Train every (method, task) without a checkpoint in ``out`` (all of them with ``force``).

    Each entry goes into ``summary``, which is written after each one. Returns the seconds taken.
    """
    start = time.perf_counter()
    for method in methods:
        for task in tasks:
            name = f"{method}_{task}"
            if (out / f"{name}.pt").is_file() and not force:
                log(f"{name}: {out / f'{name}.pt'} exists, skipped (--force retrains)")
                continue
            summary[name] = train_pair(method, task)
            write_json_atomic(summary_path, summary)
    return time.perf_counter() - start


def _with_total(summary: dict, summary_path: Path, methods: tuple[str, ...], tasks: tuple[str, ...],
                seconds: float, log: Callable[[str], None]) -> dict:
    """``summary`` with this run's ``total_s`` (and under ``total_s_by_run``), written."""
    total = round(seconds, 1)
    summary["total_s"] = total
    summary.setdefault("total_s_by_run", {})[f"{','.join(methods)}:{','.join(tasks)}"] = total  # kept across runs
    write_json_atomic(summary_path, summary)
    log(f"train-all: {total} s in all; summary in {summary_path}")
    return summary


def train_all(out: str | Path = "policies", *, methods: tuple[str, ...] = ("hitl_d",),
              tasks: tuple[str, ...] = STAGE1_TASKS, episodes: int = 3, extra_layouts: tuple[int, ...] = (),
              held_out: bool = True, steps: int = DEFAULT_STEPS, time_budget_s: float | None = DEFAULT_BUDGET_S,
              frames: int | None = None, seed: int = 0, force: bool = False, threads: int = 1,
              overrides: dict | None = None, show_progress: bool = True,
              log: Callable[[str], None] = print) -> dict:
    """Record demonstrations and train one fast policy per (method, task).

    Parameters
    ----------
    out : str or Path
        Output folder (checkpoints, ``demos/``, ``summary.json``).
    methods : tuple of str
        ``hitl_d`` and / or ``hitl_hgd``.
    tasks : tuple of str
    episodes : int
        Training episodes per task on the study layout (demonstrator seeds ``seed ...``). Up to
        ``2 x`` as many attempts are made; when fewer succeed, the longest failed attempts fill up
        (the summary marks them ``success: false``).
    extra_layouts : tuple of int
        Layout seeds of one more training episode each.
    held_out : bool
        Record the two held-out episodes and report the errors on them.
    steps : int
        Optimiser steps (the cosine schedule's length).
    time_budget_s : float, optional
        Wall-clock cap of each training run (stops early and checkpoints).
    frames : int, optional
        Stored frames per episode (default 256 for both methods, :data:`TRAIN_ALL_FRAMES`).
    seed : int
        First demonstrator seed; also the training seed.
    force : bool
        Retrain (and re-record) policies that exist.
    threads : int
        torch threads for training. One: on 2 cores shared with running simulations a fast
        HITL-D step took 0.22 s with one thread and 1.97 s with two (docs/policy.md).
    overrides : dict, optional
        ``dataclasses.replace`` keyword arguments on the fast preset (tests use tiny sizes).
    show_progress : bool
    log : callable
        Receives one line per finished stage.

    Returns
    -------
    dict
        The summary: ``"<method>_<task>"`` -> ``train_episodes`` / ``held_out_episodes`` (layout,
        demonstrator seed, ticks, success), ``frames``, ``steps``, ``record_s``, ``train_s``,
        ``eval_s``, ``policy_s``, ``final_loss``, ``held_out`` (:func:`held_out_figures` or None),
        ``label_lead_s``, ``checkpoint``; plus ``total_s`` of this run and ``total_s_by_run``
        (``"<methods>:<tasks>"`` -> the latest such run's seconds). Written to
        ``<out>/summary.json`` (merged with earlier runs).
    """
    out = Path(out)
    _check_choices(methods, episodes)
    summary_path, summary = _earlier_summary(out)
    _use_torch_threads(threads)
    def train_pair(method: str, task: str) -> dict:
        return train_one(method, task, out, episodes=episodes, extra_layouts=tuple(extra_layouts), held_out=held_out,
                         steps=steps, time_budget_s=time_budget_s, frames=frames, seed=seed, overrides=overrides,
                         show_progress=show_progress, log=log)
    seconds = _train_missing(train_pair, out, methods, tasks, force, summary, summary_path, log)
    return _with_total(summary, summary_path, methods, tasks, seconds, log)
