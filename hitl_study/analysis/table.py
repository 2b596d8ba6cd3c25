"""The results table: rows = each task and Overall; column groups = metrics; one column per method.

Cells are mean ± SE over participants of per-participant values (a participant's Overall value is
the mean of their task cells). The focal method's cell carries each baseline's mark (bold,
underline, ...) when its post-hoc test says the focal method is significantly better.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from hitl_study import constants as C
from hitl_study.analysis import names as N
from hitl_study.analysis.apa import short
from hitl_study.analysis.cells import mean_se, row_values
from hitl_study.analysis.spec import AnalysisSpec

TABLE_COLUMNS = ["row", "row_label", "metric", "metric_label", "method", "method_label",
                 "mean", "se", "n", "marks", "cell"]


@dataclass
class ResultsTable:
    """The table as data: ``frame`` (columns ``TABLE_COLUMNS``), its layout and the legend."""

    frame: pd.DataFrame
    rows: list[str]
    groups: list[tuple[str, str]]  # (metric name, label)
    methods: list[str]
    legend: str
    labels: dict = field(default_factory=dict)


def _fmt(mean: float, se: float, decimals: int) -> str:
    if math.isnan(mean):
        return "–"
    se_text = "–" if math.isnan(se) else f"{se:.{decimals}f}"
    return f"{mean:.{decimals}f} ± {se_text}"


def build_table(
    spec: AnalysisSpec,
    groups: list[tuple[str, str, int, pd.DataFrame, list[dict]]],
    rows: list[str],
    methods: list[str],
) -> ResultsTable:
    """Assemble the table.

    Parameters
    ----------
    spec : AnalysisSpec
    groups : list of tuple
        ``(metric name, label, decimals, cells, posthoc entries)`` per column group, where ``cells``
        has ``participant, method, task, value`` and the post-hoc entries have ``row, baseline,
        significant``.
    rows : list of str
        Task ids; ``Overall`` is appended.
    methods : list of str
        Column order.

    Returns
    -------
    ResultsTable
    """
    marks_of = {b.method: b.mark for b in spec.baselines}
    records = []
    for name, label, decimals, cells, posthoc in groups:
        tasks = [t for t in rows if t in set(cells[C.TASK])] or sorted(set(cells[C.TASK]))
        significant = {(e["row"], e["baseline"]) for e in posthoc if e["significant"]}
        for row in [*rows, N.OVERALL]:
            for method in methods:
                mean, se, n = mean_se(row_values(cells, method, row, tasks))
                marks = []
                if method == spec.focal:
                    marks = [marks_of[b] for b in marks_of if (row, b) in significant]
                records.append({
                    "row": row, "row_label": spec.task_label(row) if row != N.OVERALL else N.OVERALL,
                    "metric": name, "metric_label": label, "method": method,
                    "method_label": spec.method_label(method), "mean": mean, "se": se, "n": n,
                    "marks": ";".join(marks), "cell": _fmt(mean, se, decimals)})
    legend = "; ".join(
        f"{b.mark}: {spec.method_label(spec.focal)} significantly better than "
        f"{spec.method_label(b.method)}" for b in spec.baselines)
    legend = (f"Mean ± SE over participants. {legend[0].upper()}{legend[1:]} "
              f"(paired t for continuous metrics; success: exact McNemar per task, Wilcoxon "
              f"signed-rank on per-participant rates overall; "
              f"{spec.correction} correction per row, α = {short(spec.alpha)}).")
    return ResultsTable(pd.DataFrame.from_records(records, columns=TABLE_COLUMNS),
                        [*rows, N.OVERALL], [(g[0], g[1]) for g in groups], methods, legend)


def _styled(cell: str, marks: str, wrap: dict[str, str]) -> str:
    for mark in filter(None, marks.split(";")):
        cell = wrap[mark].format(cell)
    return cell


MD_WRAP = {"bold": "**{}**", "underline": "<u>{}</u>", "italic": "*{}*"}
TEX_WRAP = {"bold": r"\textbf{{{}}}", "underline": r"\underline{{{}}}", "italic": r"\textit{{{}}}"}
_TEX_ESCAPE = {"&": r"\&", "%": r"\%", "_": r"\_", "#": r"\#", "$": r"\$"}


def _tex(text: str) -> str:
    return "".join(_TEX_ESCAPE.get(ch, ch) for ch in text)


def _lookup(table: ResultsTable) -> dict:
    return {(r.row, r.metric, r.method): r for r in table.frame.itertuples(index=False)}


def to_markdown(table: ResultsTable, banner: str | None = None) -> str:
    """GitHub-flavoured markdown (underline as ``<u>``), with the legend below.

    ``banner`` (the synthetic-data warning) is written above the table as a bold quote.
    """
    cells = _lookup(table)
    labels = {r.method: r.method_label for r in table.frame.itertuples()}
    header = ["Task"] + [f"{label}<br>{labels[m]}" for _, label in table.groups for m in table.methods]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in table.rows:
        first = cells[(row, table.groups[0][0], table.methods[0])].row_label
        values = [_styled(cells[(row, g, m)].cell, cells[(row, g, m)].marks, MD_WRAP)
                  for g, _ in table.groups for m in table.methods]
        lines.append("| " + " | ".join([first, *values]) + " |")
    head = f"> **{banner}**\n\n" if banner else ""
    return head + "\n".join(lines) + f"\n\n{table.legend}\n"


def to_latex(table: ResultsTable, banner: str | None = None) -> str:
    """A booktabs ``table`` environment: grouped headers, ``\\pm`` cells, the legend as caption.

    ``banner`` (the synthetic-data warning) starts the caption.
    """
    cells = _lookup(table)
    labels = {r.method: r.method_label for r in table.frame.itertuples()}
    k = len(table.methods)
    caption = f"{banner} {table.legend}" if banner else table.legend
    lines = [r"\begin{table}[t]", r"\centering", r"\small",
             r"\begin{tabular}{l" + "c" * (k * len(table.groups)) + "}", r"\toprule"]
    lines.append(" & " + " & ".join(rf"\multicolumn{{{k}}}{{c}}{{{_tex(label)}}}"
                                    for _, label in table.groups) + r" \\")
    lines.append(" ".join(rf"\cmidrule(lr){{{2 + i * k}-{1 + (i + 1) * k}}}"
                          for i in range(len(table.groups))))
    lines.append("Task & " + " & ".join(_tex(labels[m]) for _ in table.groups
                                        for m in table.methods) + r" \\")
    lines.append(r"\midrule")
    for row in table.rows:
        if row == N.OVERALL:
            lines.append(r"\midrule")
        first = _tex(cells[(row, table.groups[0][0], table.methods[0])].row_label)
        values = [_styled(_tex(cells[(row, g, m)].cell).replace(" ± ", r" $\pm$ "),
                          cells[(row, g, m)].marks, TEX_WRAP)
                  for g, _ in table.groups for m in table.methods]
        lines.append(" & ".join([first, *values]) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}", rf"\caption{{{_tex(caption)}}}",
              r"\end{table}"]
    return "\n".join(lines).replace("α", r"$\alpha$") + "\n"


def write_table(table: ResultsTable, out: Path, banner: str | None = None) -> list[Path]:
    """Write ``table.md``, ``table.tex`` and ``table.csv`` into ``out``; returns the paths.

    ``banner`` (the synthetic-data warning) heads table.md and the LaTeX caption.
    """
    paths = [out / N.TABLE_MD, out / N.TABLE_TEX, out / N.TABLE_CSV]
    paths[0].write_text(to_markdown(table, banner), encoding="utf-8")
    paths[1].write_text(to_latex(table, banner), encoding="utf-8")
    table.frame.to_csv(paths[2], index=False)
    return paths
