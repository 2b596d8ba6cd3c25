"""Radar plots of Likert item means: one panel per task, one polygon per method.

Each baseline has its own mark: ``*`` for the first baseline of the spec, ``†`` for the second,
then ``‡``, ``§``, ``¶``, ``‖``; one, two or three marks for p below alpha, .01, .001 (the
adjusted p of the Wilcoxon signed-rank test, shown only where the focal method is the better
one). The marks sit on a second line under the item's name, and the legend names the comparison
each mark stands for. Item names are placed outside the circle, aligned away from it; the radial
labels sit halfway between two spokes; the panel title is set above the top item's label.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from hitl_study import constants as C
from hitl_study.analysis import figure_style as style
from hitl_study.analysis import names as N
from hitl_study.analysis.figures import Drawn, figure_meta
from hitl_study.analysis.spec import AnalysisSpec

PANEL_IN = 3.0             # the narrowest panel (inches): room for the circle and the item names
PANEL_MAX_IN = 3.2         # the tallest panel (inches): a one-column figure stays within a page
LABEL_OFFSET_PT = 5.0      # item names start this far outside the circle
LINE_HEIGHT = 1.25         # a text line, in font sizes
BASELINE_SYMBOLS = ("*", "†", "‡", "§", "¶", "‖")
RADIAL_LABELS = 3          # radial labels shown (the centre, the scale's minimum, has none)


def baseline_symbol(index: int) -> str:
    """The mark of the ``index``-th baseline (past the sixth: ``#7``, ``#8``, ...)."""
    return BASELINE_SYMBOLS[index] if index < len(BASELINE_SYMBOLS) else f"#{index + 1}"


def radar_marks(wilcoxon: list[dict], spec: AnalysisSpec) -> pd.DataFrame:
    """One row per Wilcoxon comparison, with the mark it puts on the item's label.

    Returns
    -------
    pandas.DataFrame
        ``row, item, focal, baseline, p_adj, significant, symbol, marker`` (``marker``: the
        baseline's symbol once, twice or three times; empty unless ``significant``).
    """
    order = [b.method for b in spec.baselines]
    rows = []
    for e in wilcoxon:
        index = order.index(e["baseline"]) if e["baseline"] in order else len(order)
        symbol = baseline_symbol(index)
        level = len(style.stars(e["p_adj"], spec.alpha)) if e["significant"] else 0
        rows.append({"row": e["row"], C.ITEM: e["item"], "focal": e["focal"],
                     "baseline": e["baseline"], "p_adj": e["p_adj"],
                     "significant": bool(e["significant"]), "symbol": symbol,
                     "marker": symbol * level if len(symbol) == 1 else (symbol if level else "")})
    return pd.DataFrame(rows, columns=["row", C.ITEM, "focal", "baseline", "p_adj", "significant",
                                       "symbol", "marker"])


def radar_legend_rows(spec: AnalysisSpec, baselines: list[str]) -> list[str]:
    """Legend rows: the comparison of each baseline's mark, the star levels, the radius."""
    likert, correction = spec.likert, style.CORRECTION_LABELS[spec.correction]
    focal = spec.method_label(spec.focal)
    rows = [f"{baseline_symbol(i)} {focal} better than {spec.method_label(b)} (Wilcoxon "
            f"signed-rank, {correction})" for i, b in enumerate(baselines)]
    rows += style.star_legend(spec.alpha)
    if len(baselines) > 1:
        rows.append(f"{', '.join(baseline_symbol(i) for i in range(1, len(baselines)))}: "
                    "the same levels")
    rows.append(f"radius: mean rating, {likert.min:g} (centre, least favorable) to "
                f"{likert.max:g} (most favorable)")
    return rows


def _grid(n_panels: int, width: float) -> tuple[int, int]:
    cols = max(1, min(n_panels, int(width // PANEL_IN)))
    return math.ceil(n_panels / cols), cols


def _item_labels(ax, items: list[str], marks: dict, top: float, font_size: float) -> None:
    """Item names outside the circle, each aligned away from it (never across a spoke)."""
    for k, item in enumerate(items):
        angle = 2 * np.pi * k / len(items)
        dx, dy = np.sin(angle), np.cos(angle)  # on screen: item 0 at the top, then clockwise
        ha = "left" if dx > 0.3 else "right" if dx < -0.3 else "center"
        va = "bottom" if dy > 0.3 else "top" if dy < -0.3 else "center"
        text = f"{item}\n{marks[item]}" if marks.get(item) else item
        ax.annotate(text, xy=(angle, top), xytext=(dx * LABEL_OFFSET_PT, dy * LABEL_OFFSET_PT),
                    textcoords="offset points", ha=ha, va=va, multialignment="center",
                    annotation_clip=False, fontsize=font_size)


def _radial_axis(ax, items: list[str], spec: AnalysisSpec) -> None:
    likert, size = spec.likert, spec.figures.font_size
    ticks = np.arange(likert.min, likert.max + 1)
    every = max(1, math.ceil((len(ticks) - 1) / RADIAL_LABELS))
    shown = {float(t) for t in ticks[::-1][::every] if t > likert.min}
    ax.set_ylim(likert.min, likert.max)
    ax.set_yticks(ticks, [f"{t:g}" if float(t) in shown else "" for t in ticks])
    ax.set_rlabel_position(180.0 / len(items))  # halfway between the first two spokes
    ax.tick_params(axis="y", labelsize=size * 0.85, pad=0)
    ax.set_xticks(2 * np.pi * np.arange(len(items)) / len(items), [""] * len(items))
    ax.set_theta_offset(np.pi / 2)
    ax.set_theta_direction(-1)
    ax.grid(color="#b0b0b0", linewidth=0.6)


def _panel(ax, cells: pd.DataFrame, task: str, items: list[str], methods: list[str],
           marks: dict, spec: AnalysisSpec) -> list[dict]:
    """One task's polygons, item names and title; returns the plotted means."""
    angles = 2 * np.pi * np.arange(len(items)) / len(items)
    rows = []
    for j, method in enumerate(methods):
        means = []
        for item in items:
            sel = cells[(cells[C.TASK] == task) & (cells[C.METHOD] == method)
                        & (cells[C.ITEM] == item)]
            spread = style.error_bars(sel[N.VALUE])
            means.append(spread["mean"])
            rows.append({C.TASK: task, C.METHOD: method, C.ITEM: item, "mean": spread["mean"],
                         "sd": spread["sd"], "se": spread["se"], "n": spread["n"]})
        colour = style.color(spec.figures, j)
        ax.plot(np.append(angles, 0.0), np.append(means, means[:1]), color=colour, lw=1.3)
        ax.fill(np.append(angles, 0.0), np.append(means, means[:1]), color=colour, alpha=0.1)
    _radial_axis(ax, items, spec)
    size = spec.figures.font_size
    _item_labels(ax, items, marks, spec.likert.max, size)
    top_lines = 2 if marks.get(items[0]) else 1
    # bold and a little apart: in regular weight the title reads as one more item name
    ax.set_title(spec.task_label(task), fontweight="bold",
                 pad=LABEL_OFFSET_PT + top_lines * size * LINE_HEIGHT + 7)
    return rows


def draw_radar(cells: pd.DataFrame, wilcoxon: list[dict], tasks: list[str], methods: list[str],
               spec: AnalysisSpec) -> Drawn:
    """Radar plots of Likert item means, one panel per task, radial axis fixed to the scale.

    Returns
    -------
    Drawn
        ``data``: ``task, method, item, mean, sd, se, n``; ``tables["markers"]``: see
        :func:`radar_marks`.
    """
    with style.styled(spec.figures):
        return _draw_radar(cells, wilcoxon, tasks, methods, spec)


def _draw_radar(cells: pd.DataFrame, wilcoxon: list[dict], tasks: list[str], methods: list[str],
                spec: AnalysisSpec) -> Drawn:
    from matplotlib.lines import Line2D

    items = [i for i in spec.likert.items if i in set(cells[C.ITEM])]
    marks = radar_marks(wilcoxon, spec)
    baselines = [b.method for b in spec.baselines if b.method in set(marks["baseline"])]
    texts = radar_legend_rows(spec, baselines)
    labels = [spec.method_label(m) for m in methods] + texts
    handles = [Line2D([], [], color=style.color(spec.figures, j), lw=1.3)
               for j in range(len(methods))] + [style.text_only_handle() for _ in texts]
    wrapped = [style.wrap_legend(label) for label in labels]
    n_rows, n_cols = _grid(len(tasks), spec.figures.width)
    spare = n_rows * n_cols > len(tasks)
    fig, axes = style.new_figure(spec.figures, _aspect(spec, n_rows, n_cols, spare, wrapped),
                                 n_rows, n_cols, projection="polar")
    rows = []
    for ax, task in zip(axes.flat, tasks):
        shown = marks[(marks["row"] == task) & (marks["marker"] != "")]
        by_item = shown.groupby(C.ITEM)["marker"].agg(" ".join).to_dict()
        rows += _panel(ax, cells, task, items, methods, by_item, spec)
    for ax in list(axes.flat)[len(tasks):]:
        ax.set_visible(False)
    if spare:  # the first empty slot of the grid holds the legend
        slot = list(axes.flat)[len(tasks)]
        slot.set_visible(True)
        slot.axis("off")
        slot.legend(handles, wrapped, loc="center", frameon=False, handlelength=1.2)
    else:
        fig.legend(handles, wrapped, loc="outside lower center", ncols=n_cols, frameon=False,
                   handlelength=1.2)
    meta = {**figure_meta("radar", "Likert item means", tasks, methods, spec, labels, []),
            "items": items, "scale": [spec.likert.min, spec.likert.max]}
    data = pd.DataFrame(rows, columns=[C.TASK, C.METHOD, C.ITEM, "mean", "sd", "se", "n"])
    return Drawn(fig, data, {"markers": marks}, meta)


def _aspect(spec: AnalysisSpec, n_rows: int, n_cols: int, spare: bool, legend: list[str]) -> float:
    """Height / width: square-ish panels, plus the legend's rows when it goes under them."""
    width, size = spec.figures.width, spec.figures.font_size
    panel = min(width / n_cols * 0.95, PANEL_MAX_IN)
    lines = 0 if spare else sum(label.count("\n") + 1 for label in legend) / n_cols + 1
    return (n_rows * panel + lines * size * LINE_HEIGHT * 1.2 / 72) / width
