"""Benchmark: the full analysis of a 12-participant study (324 trials plus forms) into a report,
and a power analysis on it.

Goals on the project's 2-core machine: <= 10 s for the analysis (statistics, every figure in PNG
and SVG, report.html); <= 10 min for ``hitl-study power`` with 1000 simulated studies for each of
7 values of n on the local backend (docs/power.md).
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

from hitl_study.analysis.example import write_example_study
from hitl_study.analysis.pipeline import run_analysis, run_statistics
from hitl_study.analysis.io import load_tables
from hitl_study.analysis.spec import AnalysisSpec

GOAL_S = 10.0
POWER_GOAL_S = 600.0
POWER_NS = (6, 8, 10, 12, 16, 20, 24)


def run_benchmarks(quick: bool = False) -> dict:
    """Time the analysis of a seeded 12-participant example study.

    Parameters
    ----------
    quick : bool
        One repetition instead of three.

    Returns
    -------
    dict
        ``n_participants, n_trials, n_score_rows, repeats, analyze_full_s`` (median wall time of
        load + statistics + table + figures + report), ``analyze_full_min_s``, ``statistics_only_s``
        (median of :func:`run_statistics` on loaded tables), ``goal_s``, ``meets_goal``;
        ``power_s`` (one power analysis, ``power_sims_per_n`` studies for each of ``power_ns``;
        1000, or 100 with ``quick``), ``power_goal_s``, ``power_meets_goal``.
    """
    repeats = 1 if quick else 3
    with tempfile.TemporaryDirectory() as tmp:
        data = write_example_study(Path(tmp) / "export", n_participants=12, seed=0)
        tables = load_tables(data=data, include_synthetic=True)
        run_statistics(tables, AnalysisSpec())  # warm imports and caches before timing
        full, stats_only = [], []
        for i in range(repeats):
            start = time.perf_counter()
            run_analysis(Path(tmp) / f"out{i}", data=data, include_synthetic=True)
            full.append(time.perf_counter() - start)
            start = time.perf_counter()
            run_statistics(tables, AnalysisSpec())
            stats_only.append(time.perf_counter() - start)
        power_s = _time_power(data, Path(tmp) / "power", sims=100 if quick else 1000)
    median = statistics.median(full)
    return {**power_s, "n_participants": 12, "n_trials": int(len(tables.trials)),
            "n_score_rows": int(len(tables.scores)), "repeats": repeats,
            "analyze_full_s": round(median, 3), "analyze_full_min_s": round(min(full), 3),
            "statistics_only_s": round(statistics.median(stats_only), 3), "goal_s": GOAL_S,
            "meets_goal": bool(median <= GOAL_S)}


def _time_power(data: Path, out: Path, sims: int) -> dict:
    """Wall time of one ``power`` run (fit, simulations, outputs) on the local backend, one job."""
    from hitl_study.analysis.power_run import run_power

    start = time.perf_counter()
    run_power(out, pilot=data, ns=POWER_NS, sims=sims, include_synthetic=True, progress=False)
    seconds = time.perf_counter() - start
    return {"power_sims_per_n": sims, "power_ns": list(POWER_NS), "power_s": round(seconds, 3),
            "power_goal_s": POWER_GOAL_S, "power_meets_goal": bool(seconds <= POWER_GOAL_S)}
