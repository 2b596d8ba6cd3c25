"""The simulated participants against published human figures: statistics, tables, a report.

``hitl-study validate-participants --report OUT`` writes, from its trial rows
(:func:`~hitl_study.workflows.validate.run_simulated_trial`), each statistic beside the human
figure it is compared with and that figure's source. None of the sources is the study this toolkit
reproduces: nothing is fitted to the result the toolkit is used to check.
docs/simulated_participants.md ("Calibration") lists the same sources.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

# Published human figures (or, where marked, our acceptance threshold), each with its source.
PUBLISHED_FIGURES = {
    "switch_share": {
        "what": "share of execution time spent switching modes",
        "human": 0.17, "band": (0.10, 0.25),
        "source": "Herlant, Holladay & Srinivasa (2016), Assistive teleoperation of robot arms via "
                  "automatic time-optimal mode switching, HRI 2016: about 17 % for able-bodied "
                  "users of a Kinova arm with a joystick; the 10-25 % band is issue #20's check",
    },
    "reaction_time_s": {
        "what": "simple visual reaction time",
        "human": 0.22, "band": (0.18, 0.26),
        "source": "simple visual reaction time of young adults, about 0.2 s (e.g. Luce (1986), "
                  "Response Times, Oxford University Press); the band is our reading",
    },
    "correction_time_s": {
        "what": "time from a wrong-way movement's start to its correction",
        "human": 0.23, "band": (0.19, 0.26),
        "source": "Keele & Posner (1968), Processing of visual feedback in rapid movements, "
                  "J. Exp. Psychol. 77: visual feedback corrects a movement after about "
                  "190-260 ms (a lower bound for noticing a wrong way)",
    },
    "rotation_s_per_deg": {
        "what": "mental rotation time per degree",
        "human": 1.0 / 60.0, "band": (0.005, 0.02),
        "source": "Shepard & Metzler (1971), Mental rotation of three-dimensional objects, "
                  "Science 171: time linear in the angle, about 60 deg/s for 3-D objects; "
                  "faster with practice (the expert end of the band is our choice)",
    },
    "cv_time": {
        "what": "between-participant coefficient of variation of completion time",
        "human": None, "band": (0.2, None),
        "source": "issue #20's acceptance threshold (>= 0.2); no single published figure is "
                  "cited here",
    },
    "success_rate": {
        "what": "success rate per task",
        "human": None, "band": (0.8, None),
        "source": "the project's acceptance threshold for Cartesian and Point-and-Go "
                  "(>= 80 % per task); no published figure is cited here",
    },
}


#: Bootstrap resamples behind the CV's interval, and their seed (the same rows, the same report).
CV_RESAMPLES, CV_SEED = 2000, 0


def _cv(values: list[float]) -> float:
    values = np.asarray(values, dtype=float)
    if values.size < 2 or values.mean() <= 0:
        return float("nan")
    return float(values.std(ddof=1) / values.mean())


def _bca_interval(samples: tuple[np.ndarray, ...], statistic, level: float) -> tuple[float, float]:
    """BCa interval of ``statistic`` over participants (samples paired by participant)."""
    from scipy.stats import bootstrap

    result = bootstrap(samples, statistic, paired=len(samples) > 1, confidence_level=level,
                       n_resamples=CV_RESAMPLES, method="BCa",
                       rng=np.random.default_rng(CV_SEED))
    return float(result.confidence_interval.low), float(result.confidence_interval.high)


def cv_interval(values: list[float], level: float = 0.95) -> tuple[float, float]:
    """Bootstrap interval of the CV of ``values``: bias-corrected and accelerated (BCa, Efron
    1987, J. Am. Stat. Assoc. 82), which the sample CV's downward bias needs.

    ``scipy.stats.bootstrap`` with :data:`CV_RESAMPLES` resamples from a generator seeded with
    :data:`CV_SEED`. Twenty participants pin a CV of 0.2 down to about +-0.03: the report shows
    how far.

    Returns
    -------
    (low, high) : tuple of float
        NaN for fewer than five values (four have 35 distinct resamples: too few to mean much);
        ``(0, 0)`` when every value is the same.
    """
    values = np.asarray(values, dtype=float)
    if values.size < 5 or values.mean() <= 0:
        return float("nan"), float("nan")
    if np.ptp(values) == 0:
        return 0.0, 0.0

    def cv(sample, axis=-1):
        return np.std(sample, ddof=1, axis=axis) / np.mean(sample, axis=axis)

    return _bca_interval((values,), cv, level)


def share_interval(parts: list[float], totals: list[float],
                   level: float = 0.95) -> tuple[float, float]:
    """Bootstrap interval of the share ``sum(parts) / sum(totals)`` (one pair per participant).

    The switching share is a ratio of sums, so participants are resampled with their own trial
    time: BCa over the pairs, as :func:`cv_interval`. Twenty participants pin a share of about
    10 % down to about +-2 points.

    Returns
    -------
    (low, high) : tuple of float
        NaN for fewer than five participants; ``(s, s)`` when every participant's share is ``s``.
    """
    parts, totals = np.asarray(parts, dtype=float), np.asarray(totals, dtype=float)
    if parts.size < 5 or totals.sum() <= 0:
        return float("nan"), float("nan")
    each = parts / totals
    if np.ptp(each) == 0:
        return float(each[0]), float(each[0])

    def share(p, t, axis=-1):
        return np.sum(p, axis=axis) / np.sum(t, axis=axis)

    return _bca_interval((parts, totals), share, level)


def task_method_stats(rows: list[dict]) -> list[dict]:
    """Per task x method: success, time and its CV, switching share and rate, rotation pauses.

    Notes
    -----
    The switching share is the summed time from stopping to switch until moving again (the
    switch cost, the press, a reaction time, and any mental rotation before the first push in the
    new mode) over the summed trial time, as Herlant et al. measure it as a share of execution
    time, with its 95 % BCa interval over participants (:func:`share_interval`). The CV is over
    the successful trials' times (one per participant), with its 95 % BCa bootstrap interval
    (:func:`cv_interval`); the success rate has its 95 % Wilson score interval
    (:func:`hitl_study.analysis.power.wilson_interval`).
    """
    from hitl_study.analysis.power import wilson_interval

    out = []
    for task, method in sorted({(r["task"], r["method"]) for r in rows}):
        sel = [r for r in rows if r["task"] == task and r["method"] == method]
        total = sum(r["time_s"] for r in sel)
        done = [r["time_s"] for r in sel if r["success"]]
        success_low, success_high = wilson_interval(len(done), len(sel))
        cv_low, cv_high = cv_interval(done)
        switching = [r.get("switch_time_s", 0.0) for r in sel]
        share_low, share_high = share_interval(switching, [r["time_s"] for r in sel])
        out.append({
            "task": task, "method": method, "n": len(sel),
            "success_rate": float(np.mean([r["success"] for r in sel])),
            "success_rate_ci_low": success_low, "success_rate_ci_high": success_high,
            "mean_time_s": float(np.mean([r["time_s"] for r in sel])),
            "cv_time": _cv(done), "cv_time_ci_low": cv_low, "cv_time_ci_high": cv_high,
            "n_successful": len(done),
            "switches_per_min": float(np.mean([r["switches"] / (r["time_s"] / 60.0) for r in sel])),
            "switch_share": float(sum(switching) / total),
            "switch_share_ci_low": share_low, "switch_share_ci_high": share_high,
            "mental_rotation_share": float(sum(r.get("mental_rotation_s", 0.0) for r in sel)
                                           / total),
        })
    return out


#: The task label of a method's switching share over all its tasks.
ALL_TASKS = "all tasks"


def pooled_switch_share(rows: list[dict]) -> list[dict]:
    """Per method run on more than one task: the switching share over all its trials.

    Herlant et al.'s 17 % is one figure over their participants' whole sessions, so this is the
    statistic that compares with it like for like; the per-task shares show how it varies with
    what a task asks (a task of long moves and few turns switches less). Each participant (seed)
    counts once, with their summed switching and trial time, in :func:`share_interval`.
    """
    out = []
    for method in sorted({r["method"] for r in rows}):
        sel = [r for r in rows if r["method"] == method]
        tasks = {r["task"] for r in sel}
        if len(tasks) < 2:
            continue
        seeds = sorted({r["seed"] for r in sel})
        parts = [sum(r.get("switch_time_s", 0.0) for r in sel if r["seed"] == s) for s in seeds]
        totals = [sum(r["time_s"] for r in sel if r["seed"] == s) for s in seeds]
        low, high = share_interval(parts, totals)
        out.append({"task": ALL_TASKS, "method": method, "n": len(seeds), "n_tasks": len(tasks),
                    "switch_share": float(sum(parts) / sum(totals)),
                    "switch_share_ci_low": low, "switch_share_ci_high": high})
    return out


def participant_stats(rows: list[dict]) -> dict:
    """Reaction times (one per participant) and correction times (every corrected axis)."""
    reaction = {r["seed"]: r["reaction_time_s"] for r in rows if "reaction_time_s" in r}
    corrections = [c for r in rows for c in r.get("corrections_s", [])]
    return {"reaction_time_s": sorted(reaction.values()), "correction_time_s": corrections}


def _summary(values: list[float]) -> dict:
    if not values:
        return {"n": 0, "median": None, "q25": None, "q75": None}
    q25, q50, q75 = np.percentile(values, [25, 50, 75])
    return {"n": len(values), "median": float(q50), "q25": float(q25), "q75": float(q75)}


def _write_csv(path: Path, records: list[dict]) -> None:
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(records[0]) if records else ["empty"])
        writer.writeheader()
        writer.writerows(records)


def _fmt(value, pattern: str = "{:.2f}") -> str:
    if value is None or (isinstance(value, float) and not np.isfinite(value)):
        return "-"
    return pattern.format(value)


def _interval(stats: dict, metric: str, pattern: str) -> str:
    """``value (low-high)`` of a statistic and its interval columns."""
    value = stats[metric]
    if f"{metric}_ci_low" not in stats:
        return _fmt(value, pattern)
    low, high = stats[f"{metric}_ci_low"], stats[f"{metric}_ci_high"]
    if not np.isfinite(low):
        return _fmt(value, pattern)
    return f"{_fmt(value, pattern)} ({_fmt(low, pattern)}-{_fmt(high, pattern)})"


def _band(ref: dict, pattern: str) -> str:
    lo, hi = ref["band"]
    if hi is None:
        return f">= {pattern.format(lo)}"
    return f"{pattern.format(lo)}-{pattern.format(hi)}"


def _report_md(stats: list[dict], people: dict, rotation: dict, figures: list[str],
               practice: str, pooled: list[dict]) -> str:
    lines = ["# Simulated participants against published human figures", "",
             "Written by `hitl-study validate-participants --report`. Each statistic of the "
             "simulated participants stands beside a human figure and its source; none of the "
             f"sources is the study this toolkit reproduces. Familiarization before each trial: "
             f"{practice}.", "",
             "## Per task and method", "",
             "| task | method | n | success (95 % CI) | mean time, s | CV of time (95 % CI) | "
             "switches / min | "
             "switching share (95 % CI) | mental rotation share |",
             "|---|---|---|---|---|---|---|---|---|"]
    for s in stats:
        lines.append(f"| {s['task']} | {s['method']} | {s['n']} | "
                     f"{_interval(s, 'success_rate', '{:.0%}')} | {s['mean_time_s']:.1f} | "
                     f"{_interval(s, 'cv_time', '{:.2f}')} | "
                     f"{s['switches_per_min']:.1f} | {_interval(s, 'switch_share', '{:.1%}')} | "
                     f"{s['mental_rotation_share']:.1%} |")
    if pooled:
        lines += ["", "Switching share over all tasks (each participant's trials together, as "
                  "Herlant et al. report it): " + "; ".join(
                      f"{s['method']} {_interval(s, 'switch_share', '{:.1%}')}" for s in pooled)
                  + "."]
    lines += ["", "## Beside the human figures", "",
              "| statistic | simulated | human | source |", "|---|---|---|---|"]
    for key, sim in _compared(stats, people, rotation, pooled):
        ref = PUBLISHED_FIGURES[key]
        human = _fmt(ref["human"], "{:.3g}") + f" ({_band(ref, '{:.3g}')})"
        lines.append(f"| {ref['what']} | {sim} | {human} | {ref['source']} |")
    lines += ["", "## Figures", ""] + [f"![{name}]({name})" for name in figures]
    lines += ["", "Data behind each figure: the CSV of the same name; everything in "
              "`calibration.json`; the trial rows in `rows.csv`.", ""]
    return "\n".join(lines)


def _compared(stats: list[dict], people: dict, rotation: dict,
              pooled: list[dict]) -> list[tuple[str, str]]:
    def per(metric: str, pattern: str, extra: tuple = ()) -> str:
        return "; ".join(f"{s['method']} {s['task']} {_interval(s, metric, pattern)}"
                         for s in (*extra, *stats) if np.isfinite(s[metric]))

    react, corr = _summary(people["reaction_time_s"]), _summary(people["correction_time_s"])
    return [
        ("switch_share", per("switch_share", "{:.1%}", tuple(pooled))),
        ("reaction_time_s", f"median {_fmt(react['median'], '{:.3f}')} s (n = {react['n']})"),
        ("correction_time_s", f"median {_fmt(corr['median'], '{:.3f}')} s, IQR "
                              f"{_fmt(corr['q25'], '{:.3f}')}-{_fmt(corr['q75'], '{:.3f}')} "
                              f"(n = {corr['n']})"),
        ("rotation_s_per_deg", f"{rotation['min']:.4f}-{rotation['max']:.4f} s/deg over the "
                               f"participants (median {rotation['median']:.4f})"),
        ("cv_time", per("cv_time", "{:.2f}")),
        ("success_rate", per("success_rate", "{:.0%}")),
    ]


def write_report(rows: list[dict], out_dir: Path) -> list[str]:
    """Write report.md, its figures (PNG and SVG), the CSVs behind them and calibration.json.

    Parameters
    ----------
    rows : list of dict
        Trial rows of :func:`~hitl_study.workflows.validate.validate`.
    out_dir : Path
        An empty directory (the caller replaces OUT with it atomically).

    Returns
    -------
    list of str
        The file names written.
    """
    from hitl_study.workflows.calibration_figures import draw_figures

    stats = task_method_stats(rows)
    pooled = pooled_switch_share(rows)
    people = participant_stats(rows)
    slopes = list({r["seed"]: r.get("rotation_s_per_deg", 0.0) for r in rows}.values()) or [0.0]
    rotation = {"min": float(min(slopes)), "max": float(max(slopes)),
                "median": float(np.median(slopes))}
    _write_csv(out_dir / "rows.csv", [{**r, "corrections_s": ";".join(
        f"{c:.3f}" for c in r.get("corrections_s", []))} for r in rows])
    _write_csv(out_dir / "task_method.csv", stats)
    _write_csv(out_dir / "participant_times.csv",
               [{"kind": k, "seconds": v} for k, vals in people.items() for v in vals])
    figures = draw_figures(stats, people, PUBLISHED_FIGURES, out_dir, pooled)
    (out_dir / "calibration.json").write_text(json.dumps({
        "references": PUBLISHED_FIGURES, "task_method": stats, "switch_share_all_tasks": pooled,
        "reaction_time_s": _summary(people["reaction_time_s"]),
        "correction_time_s": _summary(people["correction_time_s"]),
        "rotation_s_per_deg": rotation}, indent=1, default=str))
    practice = sorted({float(r.get("familiarization_s", 0.0)) for r in rows})
    practice_text = ", ".join(f"{s:g} s" for s in practice) if any(practice) else "none"
    (out_dir / "report.md").write_text(_report_md(stats, people, rotation,
                                                  [f for f in figures if f.endswith(".png")],
                                                  practice_text, pooled))
    return sorted(p.name for p in out_dir.iterdir())
