"""A seeded synthetic exported study (trials, scores, answers) for examples, tests and benchmarks.

The numbers are invented, shaped like the HITL-D study: HITL-D faster, less workload and fewer
resets than Point-and-Go, which beats Cartesian; HITL-D has one mode, so few mode switches.
"""

from __future__ import annotations

import json
from datetime import datetime, timedelta, timezone
from itertools import permutations
from pathlib import Path

import numpy as np
import pandas as pd

from hitl_study import constants as C
from hitl_study.analysis import names as N
from hitl_study.analysis.spec import LIKERT_ITEMS

METHODS = ("cartesian", "point_and_go", "hitl_d")
TASKS = ("unstack", "screwdriver", "shape_match")
TASK_TIME_S = {"unstack": 95.0, "screwdriver": 70.0, "shape_match": 110.0}
SPEED = {"cartesian": 1.0, "point_and_go": 0.8, "hitl_d": 0.6}
SUCCESS_P = {"cartesian": 0.7, "point_and_go": 0.8, "hitl_d": 0.93}
RESETS = {"cartesian": 0.6, "point_and_go": 0.4, "hitl_d": 0.15}
SWITCHES = {"cartesian": 9.0, "point_and_go": 6.0, "hitl_d": 0.3}
LIKERT_SHIFT = {"cartesian": -1.0, "point_and_go": 0.0, "hitl_d": 1.2}
TLX_SUBSCALES = ("mental", "physical", "temporal", "performance", "effort", "frustration")
TIMEOUT_S = 180.0  # the original logger recorded a failed trial as 180 s
STUDY = "example"


def _level(name: str, index: int, fallback: dict, default: float) -> float:
    return fallback.get(name, default - 0.1 * index)


def make_example_study(
    n_participants: int = 12,
    seed: int = 0,
    methods: tuple[str, ...] = METHODS,
    tasks: tuple[str, ...] = TASKS,
    n_trials: int = 3,
) -> dict[str, pd.DataFrame]:
    """Generate an exported study.

    Parameters
    ----------
    n_participants : int
        Participants ``P01``, ``P02``, ...; method orders cycle through all permutations.
    seed : int
        Seed of :func:`numpy.random.default_rng`.
    methods, tasks : tuple of str
        Controller and task ids.
    n_trials : int
        Trials per method x task.

    Returns
    -------
    dict
        ``trials`` (``constants.TRIAL_COLUMNS``), ``scores`` (``constants.SCORE_COLUMNS``: NASA-TLX
        raw and weighted and Likert items per method x task, SUS per method with task ``all``) and
        ``answers`` (``constants.ANSWER_COLUMNS``).
    """
    rng = np.random.default_rng(seed)
    orders = list(permutations(range(len(methods))))
    start = datetime(2025, 1, 6, 9, tzinfo=timezone.utc)
    trials, scores, answers = [], [], []
    for p in range(n_participants):
        pid, session = f"P{p + 1:02d}", f"P{p + 1:02d}-s1"
        skill = rng.lognormal(0.0, 0.2)
        clock = start + timedelta(days=p)
        ids = {C.STUDY: STUDY, C.PARTICIPANT: pid, C.SESSION: session, C.SYNTHETIC: 1}
        for position, m in enumerate(orders[p % len(orders)]):
            method = methods[m]
            for task in tasks:
                block = {**ids, C.BLOCK: position + 1, C.ORDER_POSITION: position + 1,
                         C.METHOD: method, C.TASK: task}
                clock = _trials(rng, block, m, skill, n_trials, clock, trials)
                form_ids = {**ids, C.METHOD: method, C.TASK: task}
                _tlx(rng, form_ids, method, m, skill, scores, answers)
                shift = _level(method, m, LIKERT_SHIFT, 0.0)
                _likert(rng, form_ids, shift, scores, answers)
            sus = float(np.clip(rng.normal(68 + 10 * shift, 8), 0, 100))
            scores.append({**ids, C.METHOD: method, C.TASK: C.ALL_TASKS, C.FORM: "sus",
                           C.SCALE: C.SUS_SCORE, C.SCORE: round(sus / 2.5) * 2.5})
    return {"trials": pd.DataFrame(trials, columns=list(C.TRIAL_COLUMNS)),
            "scores": pd.DataFrame(scores, columns=list(C.SCORE_COLUMNS)),
            "answers": pd.DataFrame(answers, columns=list(C.ANSWER_COLUMNS))}


def _trials(rng, block: dict, m: int, skill: float, n_trials: int, clock: datetime,
            trials: list) -> datetime:
    """Append one block's trial rows (``block``: ids, method, task); returns the clock after."""
    method, task = block[C.METHOD], block[C.TASK]
    for trial in range(1, n_trials + 1):
        success = rng.random() < _level(method, m, SUCCESS_P, 0.8)
        base = TASK_TIME_S.get(task, 90.0) * _level(method, m, SPEED, 0.8) * skill
        time_s = float(min(base * rng.lognormal(0.0, 0.15), TIMEOUT_S))
        time_s = TIMEOUT_S if not success else round(time_s, 2)
        resets = rng.poisson(_level(method, m, RESETS, 0.4))
        required = int(rng.binomial(resets, 0.6))
        ended = clock + timedelta(seconds=time_s)
        trials.append({**block, C.TRIAL: trial,
                       C.COMPLETION_TIME_S: time_s, C.SUCCESS: int(success),
                       C.TIMED_OUT: int(not success), C.RESETS_REQUIRED: required,
                       C.RESETS_REQUESTED: int(resets - required),
                       C.MODE_SWITCHES: int(rng.poisson(_level(method, m, SWITCHES, 5.0))),
                       C.STARTED_AT: clock.isoformat(), C.ENDED_AT: ended.isoformat()})
        clock = ended + timedelta(seconds=30)
    return clock


def _likert(rng, ids: dict, shift: float, scores: list, answers: list) -> None:
    """The Likert items (1-7) of one method x task, shifted by the method's ``shift``."""
    for item in LIKERT_ITEMS:
        value = int(np.clip(np.rint(4.5 + shift + rng.normal(0, 1.0)), 1, 7))
        scores.append({**ids, C.FORM: "likert_teleop", C.SCALE: item, C.SCORE: value})
        answers.append({**ids, C.FORM: "likert_teleop", C.ITEM: item, C.RAW: value,
                        C.SCORE: value, C.RESPONSE_TIME_S: round(rng.uniform(2, 9), 2)})


def _tlx(rng, ids: dict, method: str, m: int, skill: float, scores: list, answers: list) -> None:
    """Six TLX ratings (0-100 in steps of 5) and 15-comparison weights -> raw and weighted scores."""
    level = 60.0 * _level(method, m, SPEED, 0.8) * skill
    ratings = np.clip(np.rint((level + rng.normal(0, 10, 6)) / 5) * 5, 0, 100)
    weights = rng.multinomial(15, np.full(6, 1 / 6))
    while weights.max() > 5:  # each subscale is chosen at most 5 times in 15 pairs
        weights = rng.multinomial(15, np.full(6, 1 / 6))
    for name, rating in zip(TLX_SUBSCALES, ratings):
        answers.append({**ids, C.FORM: "nasa_tlx", C.ITEM: name, C.RAW: rating, C.SCORE: rating,
                        C.RESPONSE_TIME_S: round(rng.uniform(2, 9), 2)})
    scores.append({**ids, C.FORM: "nasa_tlx", C.SCALE: C.TLX_RAW, C.SCORE: float(ratings.mean())})
    scores.append({**ids, C.FORM: "nasa_tlx", C.SCALE: C.TLX_WEIGHTED,
                   C.SCORE: float((weights * ratings).sum() / 15)})


def write_example_study(directory: str | Path, n_participants: int = 12, seed: int = 0,
                        **kwargs) -> Path:
    """Write :func:`make_example_study` as an export directory (CSVs plus provenance.json).

    Returns
    -------
    Path
        ``directory``.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    tables = make_example_study(n_participants, seed, **kwargs)
    for name, file in (("trials", N.TRIALS_CSV), ("scores", N.SCORES_CSV), ("answers", N.ANSWERS_CSV)):
        tables[name].to_csv(directory / file, index=False)
    provenance = {"protocol_hash": f"example-seed-{seed}", "synthetic": True,
                  "generator": "hitl_study.analysis.example.make_example_study",
                  "n_participants": n_participants}
    (directory / N.PROVENANCE_JSON).write_text(json.dumps(provenance, indent=2), encoding="utf-8")
    return directory
