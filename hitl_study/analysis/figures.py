"""Box plots and bar charts of a metric per task x method, each written with the data it plots.

Box plots show per-participant cell means, every participant a point; bar charts the mean over
participants with ±1 SE, ±1 SD or a 95 % CI, the participants' points on top. On a completion-time
figure a point whose cell includes a timed-out trial is hollow, and the legend says so. Brackets
join the focal method and a baseline where their paired post-hoc test (adjusted) is below alpha;
the stars' levels are in the legend. The radar plots of Likert items are in
:mod:`hitl_study.analysis.radar`. How the figures look (size, font, palette, formats):
:mod:`hitl_study.analysis.figure_style`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from hitl_study import constants as C
from hitl_study.analysis import figure_style as style
from hitl_study.analysis import names as N
from hitl_study.analysis.cells import CELL_KEYS, metric_cells
from hitl_study.analysis.spec import AnalysisSpec, MetricSpec

BOX_ASPECT = 0.5     # height / width of a box plot or bar chart, legend beside the axes
NARROW_ASPECT = 1.0  # the same with the legend under the axes
NARROW_IN = 5.0      # narrower figures (one journal column) have the legend under the axes


@dataclass
class Drawn:
    """A drawn figure and what it shows, before it is written.

    Attributes
    ----------
    fig : matplotlib.figure.Figure
    data : pandas.DataFrame
        What is plotted (columns per figure, see the drawing functions).
    tables : dict
        Further tables behind the figure, name suffix -> DataFrame (``markers``, ``points``).
    meta : dict
        Written as ``<stem>.json``: the figure's settings, its legend rows and notes.
    """

    fig: object
    data: pd.DataFrame
    tables: dict = field(default_factory=dict)
    meta: dict = field(default_factory=dict)


def write_figure(drawn: Drawn, out: Path, stem: str, spec: AnalysisSpec) -> list[Path]:
    """Write ``<stem>.csv``, ``<stem>_<name>.csv`` per table, ``<stem>.json`` and the images.

    Returns
    -------
    list of Path
        The data files first, then one image per format of ``spec.figures.formats``.
    """
    paths = [out / f"{stem}.csv"]
    drawn.data.to_csv(paths[0], index=False)
    for name, table in drawn.tables.items():
        paths.append(out / f"{stem}_{name}.csv")
        table.to_csv(paths[-1], index=False)
    width, height = drawn.fig.get_size_inches()
    meta = {**drawn.meta, "width_in": float(width), "height_in": float(height),
            "dpi": spec.figures.dpi, "font_size": spec.figures.font_size,
            "formats": list(spec.figures.formats)}
    paths.append(out / f"{stem}.json")
    paths[-1].write_text(json.dumps(meta, indent=2, ensure_ascii=False, allow_nan=False),
                         encoding="utf-8")
    return paths + style.save(drawn.fig, out, stem, spec.figures)


def is_time(metric: MetricSpec) -> bool:
    """Whether ``metric`` is a completion time (a trials metric summing the completion time)."""
    return metric.source == "trials" and C.COMPLETION_TIME_S in metric.columns


def time_cells(metric: MetricSpec, trials: pd.DataFrame,
               spec: AnalysisSpec) -> tuple[pd.DataFrame, list[str]]:
    """Cell means of a time metric as its figures plot them, with the timed-out trials counted.

    ``trials`` are the ones the tests used (``StudyStatistics.trials``: every trial, or with
    ``completion_time: successful`` the successful ones), so the figure's markers fit its cells.

    Returns
    -------
    cells : pandas.DataFrame
        ``participant, method, task, value, n_trials, n_timeouts`` (``n_timeouts``: trials of the
        cell with ``timed_out`` = 1; NaN when the trials have no ``timed_out`` column).
    notes : list of str
        What was left out, said in the figure's legend and JSON.
    """
    notes = []
    if spec.completion_time == "successful":
        notes.append(f"successful trials only ({len(trials)} trials)")
    found = metric_cells(metric, trials, None)
    if isinstance(found, str):
        empty = pd.DataFrame(columns=[*CELL_KEYS, N.VALUE, N.N_TRIALS, N.N_TIMEOUTS])
        return empty, [*notes, found]
    if C.TIMED_OUT not in trials.columns:
        notes.append(f"no {C.TIMED_OUT} column: timeouts not marked")
        return found.cells.assign(**{N.N_TIMEOUTS: np.nan}), notes
    flags = pd.to_numeric(trials[C.TIMED_OUT], errors="coerce").fillna(0)
    counts = (trials[CELL_KEYS].assign(**{N.N_TIMEOUTS: flags})
              .groupby(CELL_KEYS)[N.N_TIMEOUTS].sum())
    cells = found.cells.merge(counts.astype(int).reset_index(), on=CELL_KEYS, how="left")
    return cells, notes


def timeout_label(trials: pd.DataFrame | None) -> str:
    """Legend row of the hollow points, naming the logged time when every timeout has the same."""
    times = set()
    if trials is not None and {C.TIMED_OUT, C.COMPLETION_TIME_S} <= set(trials.columns):
        timed_out = pd.to_numeric(trials[C.TIMED_OUT], errors="coerce") == 1
        times = set(trials.loc[timed_out, C.COMPLETION_TIME_S].round(3))
    # a no-break space: the number and its unit stay on one line of the legend
    logged = (f"logged as {next(iter(times)):g}\u00a0s" if len(times) == 1
              else "logged at the timeout")
    return f"hollow: the mean includes a timed-out trial ({logged})"


def markers(posthoc: list[dict], rows: list[str], alpha: float) -> pd.DataFrame:
    """The significance markers of paired post-hoc tests, one row per comparison.

    Returns
    -------
    pandas.DataFrame
        ``row, focal, baseline, p_adj, marker`` (marker ``*``/``**``/``***`` or empty).
    """
    entries = [{"row": e["row"], "focal": e["focal"], "baseline": e["baseline"],
                "p_adj": e["p_adj"], "marker": style.stars(e["p_adj"], alpha)}
               for e in posthoc if e["row"] in rows]
    return pd.DataFrame(entries, columns=["row", "focal", "baseline", "p_adj", "marker"])


def _brackets(ax, marks: pd.DataFrame, x_of: dict, top: float, step: float) -> None:
    """Draw a bracket with stars per significant comparison, stacked per row above ``top``."""
    levels: dict = {}
    for m in marks[marks["marker"] != ""].itertuples():
        if (m.row, m.focal) not in x_of or (m.row, m.baseline) not in x_of:
            continue
        x1, x2 = sorted((x_of[(m.row, m.focal)], x_of[(m.row, m.baseline)]))
        levels[m.row] = levels.get(m.row, 0) + 1
        y = top + step * 1.8 * levels[m.row]
        ax.plot([x1, x1, x2, x2], [y - step * 0.3, y, y, y - step * 0.3], color="black", lw=0.8)
        ax.text((x1 + x2) / 2, y, m.marker, ha="center", va="bottom")
    low, _ = ax.get_ylim()
    ax.set_ylim(low, top + step * (1.8 * max(levels.values(), default=0) + 1.4))


def _grouped_positions(tasks: list[str], methods: list[str]) -> dict:
    width = 0.8 / len(methods)
    return {(t, m): i + (j - (len(methods) - 1) / 2) * width
            for i, t in enumerate(tasks) for j, m in enumerate(methods)}


def legend_rows(spec: AnalysisSpec, posthoc: list[dict] | None, notes: list[str]) -> list[str]:
    """Text rows of a figure's legend: what the brackets compare and the star levels, or notes.

    The test is named from the entries' ``test`` (``paired t`` for ``paired_t``). ``posthoc``
    None (no tests to mark): a row says there are no markers instead.
    """
    if posthoc is None:
        return [*notes, "no markers"]
    how = ", ".join(filter(None, [style.test_label(posthoc),
                                  style.CORRECTION_LABELS[spec.correction]]))
    return [*notes, f"brackets: {spec.method_label(spec.focal)} vs a baseline ({how})",
            *style.star_legend(spec.alpha)]


def add_legend(fig, spec: AnalysisSpec, methods: list[str], rows: list[str],
               hollow: str | None = None) -> list[str]:
    """The figure's legend: method colours, hollow points, then text rows.

    Beside the axes (right) from :data:`NARROW_IN` inches wide, in two columns under them below.

    Returns
    -------
    list of str
        Every legend text, in order (written into the figure's JSON).
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [Patch(facecolor=style.color(spec.figures, j), edgecolor="black", linewidth=0.5)
               for j in range(len(methods))]
    labels = [spec.method_label(m) for m in methods]
    if hollow is not None:
        handles.append(Line2D([], [], linestyle="none", marker="o", markerfacecolor="white",
                              markeredgecolor="black", markersize=5))
        labels.append(hollow)
    handles += [style.text_only_handle() for _ in rows]
    labels += list(rows)
    figures_spec = spec.figures
    if figures_spec.width >= NARROW_IN:
        fig.legend(handles, [style.wrap_legend(label) for label in labels],
                   loc="outside right upper", frameon=False, handlelength=1.2, handletextpad=0.5)
    else:  # two columns under the axes, each row wrapped to half the width
        chars = style.chars_in(figures_spec.width / 2, figures_spec) - 4
        fig.legend(handles, [style.wrap_legend(label, chars) for label in labels],
                   loc="outside lower center", ncols=2, frameon=False, handlelength=1.2,
                   handletextpad=0.5)
    return labels


def _points(ax, values: pd.DataFrame, x: float, spread: float, colour: str, rng) -> None:
    """Per-participant points around ``x``; hollow where the cell includes a timed-out trial."""
    hollow = (values[N.N_TIMEOUTS].fillna(0).to_numpy() > 0 if N.N_TIMEOUTS in values
              else np.zeros(len(values), bool))
    xs = x + rng.uniform(-spread, spread, len(values))
    ys = values[N.VALUE].to_numpy()
    if (~hollow).any():
        ax.scatter(xs[~hollow], ys[~hollow], s=12, facecolor=colour, edgecolor="black",
                   linewidth=0.3, zorder=3)
    if hollow.any():  # a thicker edge in the method's colour: hollow, yet still its method's
        ax.scatter(xs[hollow], ys[hollow], s=12, facecolor="white", edgecolor=colour,
                   linewidth=0.9, zorder=3)


def _aspect(spec: AnalysisSpec) -> float:
    return BOX_ASPECT if spec.figures.width >= NARROW_IN else NARROW_ASPECT


def _layout(ax, tasks: list[str], label: str, spec: AnalysisSpec) -> None:
    """Task names under their groups (wrapped to a group's width), the metric on the y axis."""
    share = 0.7 if spec.figures.width >= NARROW_IN else 0.85  # of the width the axes get
    chars = style.chars_in(spec.figures.width * share / len(tasks), spec.figures) - 1
    ax.set_xticks(range(len(tasks)), [style.wrap_legend(spec.task_label(t), chars) for t in tasks])
    ax.set_xlim(-0.5, len(tasks) - 0.5)
    ax.set_ylabel(label)
    ax.spines[["top", "right"]].set_visible(False)


def figure_meta(kind: str, label: str, tasks: list[str], methods: list[str], spec: AnalysisSpec,
                legend: list[str], notes: list[str]) -> dict:
    """What ``<stem>.json`` says about a figure besides its size: levels, colours, legend rows."""
    return {"figure": kind, "label": label, "tasks": tasks, "methods": methods,
            "colors": {m: style.color(spec.figures, j) for j, m in enumerate(methods)},
            "legend": legend, "notes": notes, "completion_time": spec.completion_time,
            "alpha": spec.alpha, "correction": spec.correction}


def draw_box(cells: pd.DataFrame, posthoc: list[dict] | None, label: str, tasks: list[str],
             methods: list[str], spec: AnalysisSpec, hollow: str | None = None,
             notes: list[str] = ()) -> Drawn:
    """Box plots of per-participant cell means per task x method, points overlaid, with markers.

    Parameters
    ----------
    cells : pandas.DataFrame
        ``participant, method, task, value`` and, for a time metric, ``n_trials, n_timeouts``.
    posthoc : list of dict or None
        Paired post-hoc entries (``row, focal, baseline, p_adj``); None draws no markers.
    hollow : str, optional
        Legend row of hollow points (cells with a timed-out trial); None for other metrics.

    Returns
    -------
    Drawn
        ``data``: the plotted points (``task, method, participant, value`` and, for a time
        metric, ``n_trials, n_timeouts, timed_out``); ``tables["markers"]``: ``row, focal,
        baseline, p_adj, marker``.
    """
    with style.styled(spec.figures):
        return _draw_box(cells, posthoc, label, tasks, methods, spec, hollow, notes)


def _draw_box(cells: pd.DataFrame, posthoc: list[dict] | None, label: str, tasks: list[str],
              methods: list[str], spec: AnalysisSpec, hollow: str | None = None,
              notes: list[str] = ()) -> Drawn:
    x_of, width = _grouped_positions(tasks, methods), 0.8 / len(methods)
    fig, axes = style.new_figure(spec.figures, _aspect(spec))
    ax, rng = axes[0][0], np.random.default_rng(0)  # jitter only: fixed so figures are reproducible
    plotted = cells[cells[C.TASK].isin(tasks) & cells[C.METHOD].isin(methods)]
    for j, method in enumerate(methods):
        colour = style.color(spec.figures, j)
        for task in tasks:
            values = plotted[(plotted[C.METHOD] == method) & (plotted[C.TASK] == task)]
            if values.empty:
                continue
            ax.boxplot([values[N.VALUE].to_numpy()], positions=[x_of[(task, method)]],
                       widths=width * 0.8, patch_artist=True, showfliers=False,
                       boxprops={"facecolor": colour, "alpha": 0.45},
                       medianprops={"color": "black"})
            _points(ax, values, x_of[(task, method)], width * 0.2, colour, rng)
    marks = markers(posthoc or [], tasks, spec.alpha)
    top = style.finite_max(plotted[N.VALUE])
    span = (top - float(plotted[N.VALUE].min())) if not plotted.empty else 0.0
    _brackets(ax, marks, x_of, top, (span or 1.0) * 0.07)
    _layout(ax, tasks, label, spec)
    rows = legend_rows(spec, posthoc, list(notes))
    legend = add_legend(fig, spec, methods, rows, hollow)
    meta = figure_meta("box", label, tasks, methods, spec, legend, list(notes))
    return Drawn(fig, _with_timeouts(plotted), {"markers": marks}, meta)


def _with_timeouts(cells: pd.DataFrame) -> pd.DataFrame:
    columns = [C.TASK, C.METHOD, C.PARTICIPANT, N.VALUE]
    if N.N_TIMEOUTS not in cells:
        return cells[columns].reset_index(drop=True)
    out = cells[[*columns, N.N_TRIALS, N.N_TIMEOUTS]].reset_index(drop=True)
    return out.assign(**{C.TIMED_OUT: out[N.N_TIMEOUTS].fillna(0) > 0})


def bar_summary(cells: pd.DataFrame, tasks: list[str], methods: list[str],
                kind: str) -> pd.DataFrame:
    """Mean and spread per method x task over per-participant cell means.

    Returns
    -------
    pandas.DataFrame
        ``task, method, mean, sd, se, ci95, n, error, error_low, error_high`` (``error``: the
        kind drawn; ``error_low``/``error_high``: the whisker ends, mean -/+ that kind) and, when
        ``cells`` counts timeouts, ``n_timeouts`` (cells of the bar with a timed-out trial).
    """
    rows = []
    for method in methods:
        for task in tasks:
            sel = cells[(cells[C.METHOD] == method) & (cells[C.TASK] == task)]
            spread = style.error_bars(sel[N.VALUE])
            row = {C.TASK: task, C.METHOD: method, **spread, "error": kind,
                   "error_low": spread["mean"] - spread[kind],
                   "error_high": spread["mean"] + spread[kind]}
            if N.N_TIMEOUTS in cells:
                row[N.N_TIMEOUTS] = int((sel[N.N_TIMEOUTS].fillna(0) > 0).sum())
            rows.append(row)
    columns = [C.TASK, C.METHOD, "mean", "sd", "se", "ci95", "n", "error", "error_low",
               "error_high"] + ([N.N_TIMEOUTS] if N.N_TIMEOUTS in cells else [])
    return pd.DataFrame(rows, columns=columns)


def draw_bars(cells: pd.DataFrame, posthoc: list[dict] | None, label: str, tasks: list[str],
              methods: list[str], spec: AnalysisSpec, hollow: str | None = None,
              notes: list[str] = ()) -> Drawn:
    """Mean of per-participant cell means per method per task, with error bars and the points.

    The error bars are ``spec.figures.error_bars``: ±1 SE, ±1 SD or the t-based 95 % CI.

    Returns
    -------
    Drawn
        ``data``: see :func:`bar_summary`; ``tables["markers"]`` as in :func:`draw_box`;
        ``tables["points"]``: the participants' points (columns as :func:`draw_box`'s data).
    """
    with style.styled(spec.figures):
        return _draw_bars(cells, posthoc, label, tasks, methods, spec, hollow, notes)


def _draw_bars(cells: pd.DataFrame, posthoc: list[dict] | None, label: str, tasks: list[str],
               methods: list[str], spec: AnalysisSpec, hollow: str | None = None,
               notes: list[str] = ()) -> Drawn:
    x_of, width = _grouped_positions(tasks, methods), 0.8 / len(methods)
    kind = spec.figures.error_bars
    plotted = cells[cells[C.TASK].isin(tasks) & cells[C.METHOD].isin(methods)]
    data = bar_summary(plotted, tasks, methods, kind)
    fig, axes = style.new_figure(spec.figures, _aspect(spec))
    ax, rng = axes[0][0], np.random.default_rng(0)
    for j, method in enumerate(methods):
        colour = style.color(spec.figures, j)
        for row in data[data[C.METHOD] == method].itertuples():
            bar = getattr(row, kind)
            ax.bar(x_of[(row.task, method)], row.mean, width * 0.9, color=colour, alpha=0.7,
                   yerr=None if np.isnan(bar) else bar, capsize=3,
                   error_kw={"lw": 0.8, "zorder": 4})
            values = plotted[(plotted[C.METHOD] == method) & (plotted[C.TASK] == row.task)]
            _points(ax, values, x_of[(row.task, method)], width * 0.25, colour, rng)
    marks = markers(posthoc or [], tasks, spec.alpha)
    top = max(style.finite_max(data["error_high"]), style.finite_max(plotted[N.VALUE]))
    _brackets(ax, marks, x_of, top, max(top, 1.0) * 0.07)
    _layout(ax, tasks, label, spec)
    whiskers = f"bar: mean; whiskers: {style.ERROR_LABELS[kind]} over participants"
    rows = legend_rows(spec, posthoc, [whiskers, *notes])
    legend = add_legend(fig, spec, methods, rows, hollow)
    meta = figure_meta("bars", label, tasks, methods, spec, legend, list(notes))
    return Drawn(fig, data, {"markers": marks, "points": _with_timeouts(plotted)},
                 {**meta, "error_bars": kind})
