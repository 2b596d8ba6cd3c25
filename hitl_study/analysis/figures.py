"""Figures, each saved as PNG/SVG together with the CSV of what it plots.

Radar plots of Likert means per task, box plots of a metric per task x method with per-participant
points, and a bar chart of a metric's means per method per task with error bars. Significance
markers come from our own paired post-hoc p-values (adjusted): * < .05, ** < .01, *** < .001 (only
below alpha).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from hitl_study import constants as C  # noqa: E402
from hitl_study.analysis import names as N  # noqa: E402
from hitl_study.analysis.apa import short  # noqa: E402
from hitl_study.analysis.cells import mean_se  # noqa: E402
from hitl_study.analysis.spec import AnalysisSpec  # noqa: E402

COLORS = ("#4C72B0", "#DD8452", "#55A868", "#C44E52", "#8172B3", "#937860")


def stars(p: float | None, alpha: float) -> str:
    """``***``/``**``/``*`` for p below .001/.01/alpha, else ``""``."""
    if p is None or not p < alpha:
        return ""
    return "***" if p < 0.001 else "**" if p < 0.01 else "*"


def _save(fig, out: Path, stem: str, spec: AnalysisSpec) -> list[Path]:
    paths = []
    # text stays text in SVG: smaller files, faster to write, searchable in the report
    with plt.rc_context({"svg.fonttype": "none"}):
        for fmt in spec.figures.formats:
            path = out / f"{stem}.{fmt}"
            fig.savefig(path, format=fmt, dpi=spec.figures.dpi, bbox_inches="tight",
                        metadata={"Date": None} if fmt == "svg" else None)
            paths.append(path)
    plt.close(fig)
    return paths


def _markers(posthoc: list[dict], spec: AnalysisSpec) -> pd.DataFrame:
    rows = [{"row": e["row"], "focal": e["focal"], "baseline": e["baseline"],
             "p_adj": e["p_adj"], "marker": stars(e["p_adj"], spec.alpha)} for e in posthoc]
    return pd.DataFrame(rows, columns=["row", "focal", "baseline", "p_adj", "marker"])


def _brackets(ax, markers: pd.DataFrame, x_of: dict, top: float, step: float) -> None:
    """Draw a bracket with stars per significant comparison, stacked per row above ``top``."""
    levels: dict = {}
    for m in markers[markers["marker"] != ""].itertuples():
        if (m.row, m.focal) not in x_of or (m.row, m.baseline) not in x_of:
            continue
        x1, x2 = sorted((x_of[(m.row, m.focal)], x_of[(m.row, m.baseline)]))
        levels[m.row] = levels.get(m.row, 0) + 1
        y = top + step * 1.6 * levels[m.row]
        ax.plot([x1, x1, x2, x2], [y - step * 0.3, y, y, y - step * 0.3], color="black", lw=0.8)
        ax.text((x1 + x2) / 2, y - step * 0.1, m.marker, ha="center", va="bottom", fontsize=9)
    if levels:
        low, _ = ax.get_ylim()
        ax.set_ylim(low, top + step * (1.6 * max(levels.values()) + 1.2))


def _grouped_positions(tasks: list[str], methods: list[str]) -> dict:
    width = 0.8 / len(methods)
    return {(t, m): i + (j - (len(methods) - 1) / 2) * width
            for i, t in enumerate(tasks) for j, m in enumerate(methods)}


def _legend(ax, methods: list[str], spec: AnalysisSpec) -> None:
    handles = [plt.Rectangle((0, 0), 1, 1, color=COLORS[j % len(COLORS)]) for j in range(len(methods))]
    ax.legend(handles, [spec.method_label(m) for m in methods], fontsize=8, frameon=False,
              loc="upper left", bbox_to_anchor=(1.0, 1.0))


def box_plot(cells: pd.DataFrame, posthoc: list[dict], label: str, stem: str, tasks: list[str],
             methods: list[str], spec: AnalysisSpec, out: Path) -> list[Path]:
    """Box plots of per-participant cell means per task x method, points overlaid, with markers.

    Writes ``<stem>.csv`` (``task, method, participant, value``: the plotted points) and
    ``<stem>_markers.csv`` (``row, focal, baseline, p_adj, marker``).
    """
    x_of = _grouped_positions(tasks, methods)
    width = 0.8 / len(methods)
    fig, ax = plt.subplots(figsize=(1.2 + 2.0 * len(tasks), 3.6))
    rng = np.random.default_rng(0)  # jitter only: fixed so figures are reproducible
    for j, method in enumerate(methods):
        for task in tasks:
            values = cells[(cells[C.METHOD] == method) & (cells[C.TASK] == task)][N.VALUE]
            if values.empty:
                continue
            x = x_of[(task, method)]
            ax.boxplot([values.to_numpy()], positions=[x], widths=width * 0.8, patch_artist=True,
                       showfliers=False, boxprops={"facecolor": COLORS[j % len(COLORS)], "alpha": 0.45},
                       medianprops={"color": "black"})
            ax.scatter(x + rng.uniform(-width * 0.2, width * 0.2, len(values)), values, s=9,
                       color=COLORS[j % len(COLORS)], edgecolor="black", linewidth=0.3, zorder=3)
    plotted = cells[cells[C.TASK].isin(tasks) & cells[C.METHOD].isin(methods)]
    markers = _markers([e for e in posthoc if e["row"] in tasks], spec)
    if not plotted.empty:
        top = float(plotted[N.VALUE].max())
        span = top - float(plotted[N.VALUE].min()) or 1.0
        _brackets(ax, markers, x_of, top, span * 0.07)
    ax.set_xticks(range(len(tasks)), [spec.task_label(t) for t in tasks])
    ax.set_ylabel(label)
    ax.set_title(f"{label} per participant (paired t, {spec.correction}: * p < {short(spec.alpha)})",
                 fontsize=9)
    _legend(ax, methods, spec)
    plotted[[C.TASK, C.METHOD, C.PARTICIPANT, N.VALUE]].to_csv(out / f"{stem}.csv", index=False)
    markers.to_csv(out / f"{stem}_markers.csv", index=False)
    return [out / f"{stem}.csv", out / f"{stem}_markers.csv", *_save(fig, out, stem, spec)]


def bar_chart(cells: pd.DataFrame, posthoc: list[dict], label: str, stem: str, tasks: list[str],
              methods: list[str], spec: AnalysisSpec, out: Path) -> list[Path]:
    """Mean of per-participant cell means per method per task with SE or SD error bars.

    Writes ``<stem>.csv`` (``task, method, mean, se, sd, n, error``) and ``<stem>_markers.csv``.
    """
    x_of = _grouped_positions(tasks, methods)
    width = 0.8 / len(methods)
    error = spec.figures.error_bars
    rows = []
    fig, ax = plt.subplots(figsize=(1.2 + 2.0 * len(tasks), 3.4))
    for j, method in enumerate(methods):
        for task in tasks:
            values = cells[(cells[C.METHOD] == method) & (cells[C.TASK] == task)][N.VALUE]
            mean, se, n = mean_se(values)
            sd = float(values.std(ddof=1)) if n > 1 else float("nan")
            rows.append({C.TASK: task, C.METHOD: method, "mean": mean, "se": se, "sd": sd, "n": n,
                         "error": error})
            bar = se if error == "se" else sd
            ax.bar(x_of[(task, method)], mean, width * 0.9, color=COLORS[j % len(COLORS)],
                   yerr=None if np.isnan(bar) else bar, capsize=3, error_kw={"lw": 0.8})
    data = pd.DataFrame(rows)
    markers = _markers([e for e in posthoc if e["row"] in tasks], spec)
    tops = (data["mean"] + data[error].fillna(0)).max() if not data.empty else 0.0
    _brackets(ax, markers, x_of, float(np.nan_to_num(tops)), max(float(np.nan_to_num(tops)), 1.0) * 0.07)
    ax.set_xticks(range(len(tasks)), [spec.task_label(t) for t in tasks])
    ax.set_ylabel(f"{label} (mean ± {error.upper()})")
    ax.set_title(f"Error bars: ±1 {error.upper()} over participants; "
                 f"* p < {short(spec.alpha)} (paired t, {spec.correction})", fontsize=9)
    _legend(ax, methods, spec)
    data.to_csv(out / f"{stem}.csv", index=False)
    markers.to_csv(out / f"{stem}_markers.csv", index=False)
    return [out / f"{stem}.csv", out / f"{stem}_markers.csv", *_save(fig, out, stem, spec)]


def radar(cells: pd.DataFrame, wilcoxon: list[dict], tasks: list[str], methods: list[str],
          spec: AnalysisSpec, out: Path, stem: str = "likert_radar") -> list[Path]:
    """Radar plots of Likert item means, one panel per task, one polygon per method, radial axis
    fixed to the scale's range. An item label gets ``*`` when the focal method is significantly
    better than a baseline on it (Wilcoxon, adjusted).

    Writes ``<stem>.csv`` (``task, method, item, mean, se, n, marker``).
    """
    likert = spec.likert
    items = [i for i in likert.items if i in set(cells[C.ITEM])]
    angles = np.linspace(0, 2 * np.pi, len(items), endpoint=False)
    better = {(e["row"], e["item"]) for e in wilcoxon if e["significant"]}
    fig, axes = plt.subplots(1, len(tasks), figsize=(4.0 * len(tasks) + 1.2, 3.8),
                             subplot_kw={"projection": "polar"}, squeeze=False)
    fig.subplots_adjust(wspace=0.55)
    rows = []
    for ax, task in zip(axes[0], tasks):
        for j, method in enumerate(methods):
            means = []
            for item in items:
                sel = cells[(cells[C.TASK] == task) & (cells[C.METHOD] == method) & (cells[C.ITEM] == item)]
                mean, se, n = mean_se(sel[N.VALUE])
                means.append(mean)
                rows.append({C.TASK: task, C.METHOD: method, C.ITEM: item, "mean": mean, "se": se,
                             "n": n, "marker": "*" if (task, item) in better else ""})
            closed = np.append(means, means[:1])
            ax.plot(np.append(angles, angles[:1]), closed, color=COLORS[j % len(COLORS)], lw=1.3,
                    label=spec.method_label(method))
            ax.fill(np.append(angles, angles[:1]), closed, color=COLORS[j % len(COLORS)], alpha=0.1)
        ax.set_xticks(angles, [i + ("*" if (task, i) in better else "") for i in items], fontsize=7)
        ax.set_ylim(likert.min, likert.max)
        ax.set_yticks(np.arange(likert.min, likert.max + 1))
        ax.tick_params(axis="y", labelsize=6)
        ax.set_title(spec.task_label(task), fontsize=9, pad=12)
    axes[0][-1].legend(fontsize=7, frameon=False, loc="upper left", bbox_to_anchor=(1.1, 1.1))
    fig.suptitle(f"Likert means ({likert.min:g} least .. {likert.max:g} most favorable); "
                 f"* {spec.method_label(spec.focal)} better than a baseline (Wilcoxon, "
                 f"{spec.correction}, p < {short(spec.alpha)})", fontsize=8, y=1.02)
    pd.DataFrame(rows).to_csv(out / f"{stem}.csv", index=False)
    return [out / f"{stem}.csv", *_save(fig, out, stem, spec)]
