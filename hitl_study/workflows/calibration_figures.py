"""The calibration report's figures (matplotlib, PNG and SVG), each with the CSV behind it."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np


def _bars(ax, stats: list[dict], metric: str, percent: bool) -> list[dict]:
    """Grouped bars: one group per task, one bar per method; returns the plotted records."""
    tasks = sorted({s["task"] for s in stats})
    methods = sorted({s["method"] for s in stats})
    width = 0.8 / max(len(methods), 1)
    scale = 100 if percent else 1
    bounds = (f"{metric}_ci_low", f"{metric}_ci_high")
    keys = [metric] + [b for b in bounds if all(b in s for s in stats)]  # error bars where known
    records = []
    for i, method in enumerate(methods):
        for task in tasks:
            match = [s for s in stats if s["task"] == task and s["method"] == method]
            records.append({"task": task, "method": method,
                            **{k: float(match[0][k]) if match else float("nan") for k in keys}})
        mine = records[-len(tasks):]
        values = scale * np.array([r[metric] for r in mine])
        yerr = None
        if len(keys) == 3:
            lows, highs = (scale * np.array([r[b] for r in mine]) for b in bounds)
            yerr = np.nan_to_num(np.vstack([values - lows, highs - values]))
        ax.bar(np.arange(len(tasks)) + (i - (len(methods) - 1) / 2) * width, values, width,
               yerr=yerr, capsize=2, label=method)
    ax.set_xticks(np.arange(len(tasks)), tasks)
    ax.legend(fontsize=8)
    return records


def _reference(ax, ref: dict, percent: bool) -> None:
    scale = 100 if percent else 1
    lo, hi = ref["band"]
    if hi is not None:
        ax.axhspan(lo * scale, hi * scale, color="0.85", zorder=0, label="published band")
    else:
        ax.axhline(lo * scale, color="0.4", linestyle="--", label="threshold")
    if ref["human"] is not None:
        ax.axhline(ref["human"] * scale, color="k", label="human")


def _save(fig, out_dir: Path, name: str, records: list[dict]) -> list[str]:
    fig.tight_layout()
    fig.savefig(out_dir / f"{name}.png", dpi=120)
    fig.savefig(out_dir / f"{name}.svg")
    with (out_dir / f"{name}.csv").open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(records[0]) if records else ["empty"])
        writer.writeheader()
        writer.writerows(records)
    return [f"{name}.png", f"{name}.svg", f"{name}.csv"]


def _times(ax, values: list[float], ref: dict, title: str) -> None:
    lo, hi = ref["band"]
    ax.axvspan(lo, hi, color="0.85", label="published band")
    if values:
        ax.hist(values, bins=min(20, max(5, len(values) // 2)), color="C0", label="simulated")
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("s")
    ax.legend(fontsize=8)


def draw_figures(stats: list[dict], people: dict, references: dict, out_dir: Path,
                 pooled: list[dict] = ()) -> list[str]:
    """Switching share (per task, and ``pooled`` over all tasks), CV of completion time, success,
    reaction / correction times."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    for metric, label, percent in (("switch_share", "time switching modes, %", True),
                                   ("cv_time", "CV of completion time", False),
                                   ("success_rate", "success, %", True)):
        fig, ax = plt.subplots(figsize=(6.4, 3.6))
        _reference(ax, references[metric], percent)
        records = _bars(ax, [*pooled, *stats] if metric == "switch_share" else stats, metric,
                        percent)
        ax.set_ylabel(label)
        ax.set_title(references[metric]["what"], fontsize=9)
        written += _save(fig, out_dir, metric, records)
        plt.close(fig)
    fig, axes = plt.subplots(1, 2, figsize=(8.0, 3.2))
    _times(axes[0], people["reaction_time_s"], references["reaction_time_s"], "reaction time")
    _times(axes[1], people["correction_time_s"], references["correction_time_s"],
           "wrong-way turn noticed after")
    records = [{"kind": k, "seconds": v} for k in ("reaction_time_s", "correction_time_s")
               for v in people[k]]
    written += _save(fig, out_dir, "times", records)
    plt.close(fig)
    return written
