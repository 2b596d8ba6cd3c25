"""The results table: rows = each task and Overall; column groups = metrics; one column per method.

Cells summarise per-participant values (a participant's Overall value is the mean of their task
cells) as the metric's ``summary`` says: mean ± SE (the default), mean ± SD or median [Q1, Q3].
The focal method's cell carries each baseline's mark (bold, underline, ...) when its post-hoc
test says the focal method is significantly better. The same code writes the optional Likert
table (median [IQR] per item, method and task).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from hitl_study import constants as C
from hitl_study.analysis import names as N
from hitl_study.analysis.apa import short
from hitl_study.analysis.cells import row_values
from hitl_study.analysis.descriptives import describe
from hitl_study.analysis.spec import AnalysisSpec

TABLE_COLUMNS = ["row", "row_label", "metric", "metric_label", "method", "method_label",
                 "mean", "se", "sd", "median", "q1", "q3", "n", "summary", "marks", "cell"]
SUMMARY_WORDS = {"mean_se": "mean ± SE", "mean_sd": "mean ± SD", "median_iqr": "median [IQR]"}


@dataclass
class TableGroup:
    """One column group: a metric's cell means, how they are summarised, and its post-hoc tests.

    ``posthoc`` entries need ``row, baseline, significant``.
    """

    name: str
    label: str
    decimals: int
    cells: pd.DataFrame
    posthoc: list[dict]
    summary: str = "mean_se"


@dataclass
class ResultsTable:
    """The table as data: ``frame`` (columns ``TABLE_COLUMNS``), its layout, legend and footnotes."""

    frame: pd.DataFrame
    rows: list[str]
    groups: list[tuple[str, str]]  # (metric name, label)
    methods: list[str]
    legend: str
    labels: dict = field(default_factory=dict)
    footnotes: list[str] = field(default_factory=list)


def _fmt(stats: dict, summary: str, decimals: int) -> str:
    """A cell's text: ``12.3 ± 1.4`` or ``12.0 [10.5, 14.0]``; ``–`` for what is undefined."""
    def text(value: float) -> str:
        return "–" if math.isnan(value) else f"{value:.{decimals}f}"

    if summary == "median_iqr":
        center = stats["median"]
        return "–" if math.isnan(center) else f"{text(center)} [{text(stats['q1'])}, {text(stats['q3'])}]"
    spread = stats["se"] if summary == "mean_se" else stats["sd"]
    return "–" if math.isnan(stats["mean"]) else f"{text(stats['mean'])} ± {text(spread)}"


def _legend_head(groups: list[TableGroup]) -> str:
    """``Mean ± SE over participants.``, or per metric when the summaries differ."""
    kinds = {g.summary for g in groups}
    if len(kinds) == 1:
        word = SUMMARY_WORDS[kinds.pop()]
        return f"{word[0].upper()}{word[1:]} over participants."
    parts = "; ".join(f"{g.label}: {SUMMARY_WORDS[g.summary]}" for g in groups)
    return f"Over participants, {parts}."


MAIN_TESTS = ("continuous metrics: paired t, or Wilcoxon signed-rank where a metric's test is "
              "friedman or art_anova; success: exact McNemar per task, Wilcoxon signed-rank on "
              "per-participant rates overall")


def build_table(
    spec: AnalysisSpec,
    groups: list[TableGroup],
    rows: list[str],
    methods: list[str],
    overall: bool = True,
    tests: str = MAIN_TESTS,
) -> ResultsTable:
    """Assemble the table.

    Parameters
    ----------
    spec : AnalysisSpec
    groups : list of TableGroup
        One per column group (``cells`` has ``participant, method, task, value``).
    rows : list of str
        Task ids; ``Overall`` is appended when ``overall``.
    methods : list of str
        Column order.
    overall : bool
        Add the Overall row (the Likert table has none: its items are tested per task).
    tests : str
        The post-hoc tests behind the marks, as the legend names them.

    Returns
    -------
    ResultsTable
    """
    marks_of = {b.method: b.mark for b in spec.baselines}
    records = []
    table_rows = [*rows, N.OVERALL] if overall else list(rows)
    for group in groups:
        cells = group.cells
        tasks = [t for t in rows if t in set(cells[C.TASK])] or sorted(set(cells[C.TASK]))
        significant = {(e["row"], e["baseline"]) for e in group.posthoc if e["significant"]}
        for row in table_rows:
            for method in methods:
                stats = describe(row_values(cells, method, row, tasks))
                marks = []
                if method == spec.focal:
                    marks = [marks_of[b] for b in marks_of if (row, b) in significant]
                records.append({
                    "row": row, "row_label": spec.task_label(row) if row != N.OVERALL else N.OVERALL,
                    "metric": group.name, "metric_label": group.label, "method": method,
                    "method_label": spec.method_label(method),
                    **{k: stats[k] for k in ("mean", "se", "sd", "median", "q1", "q3", "n")},
                    "summary": group.summary, "marks": ";".join(marks),
                    "cell": _fmt(stats, group.summary, group.decimals)})
    legend = "; ".join(
        f"{b.mark}: {spec.method_label(spec.focal)} significantly better than "
        f"{spec.method_label(b.method)}" for b in spec.baselines)
    legend = (f"{_legend_head(groups)} {legend[0].upper()}{legend[1:]} ({tests}; "
              f"{spec.correction} correction per row, α = {short(spec.alpha)}).")
    return ResultsTable(pd.DataFrame.from_records(records, columns=TABLE_COLUMNS),
                        table_rows, [(g.name, g.label) for g in groups], methods, legend)


def _styled(cell: str, marks: str, wrap: dict[str, str]) -> str:
    for mark in filter(None, marks.split(";")):
        cell = wrap[mark].format(cell)
    return cell


MD_WRAP = {"bold": "**{}**", "underline": "<u>{}</u>", "italic": "*{}*"}
TEX_WRAP = {"bold": r"\textbf{{{}}}", "underline": r"\underline{{{}}}", "italic": r"\textit{{{}}}"}
TEX_SYMBOLS = {"α": r"$\alpha$", "ε": r"$\varepsilon$", "×": r"$\times$"}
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
    notes = "".join(f"\n{note}\n" for note in table.footnotes)
    return head + "\n".join(lines) + f"\n\n{table.legend}\n" + notes


def to_latex(table: ResultsTable, banner: str | None = None) -> str:
    """A booktabs ``table`` environment: grouped headers, ``\\pm`` cells, the legend as caption.

    ``banner`` (the synthetic-data warning) starts the caption.
    """
    cells = _lookup(table)
    labels = {r.method: r.method_label for r in table.frame.itertuples()}
    k = len(table.methods)
    caption = f"{banner} {table.legend}" if banner else table.legend
    caption = " ".join([caption, *table.footnotes])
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
    text = "\n".join(lines)
    for char, tex in TEX_SYMBOLS.items():  # the footnotes' symbols, for pdflatex too
        text = text.replace(char, tex)
    return text + "\n"


def write_table(table: ResultsTable, out: Path, banner: str | None = None,
                stem: str = "table") -> list[Path]:
    """Write ``{stem}.md``, ``{stem}.tex`` and ``{stem}.csv`` into ``out``; returns the paths.

    ``banner`` (the synthetic-data warning) heads the markdown and the LaTeX caption; the
    footnotes follow the legend in both.
    """
    paths = [out / f"{stem}.md", out / f"{stem}.tex", out / f"{stem}.csv"]
    paths[0].write_text(to_markdown(table, banner), encoding="utf-8")
    paths[1].write_text(to_latex(table, banner), encoding="utf-8")
    table.frame.to_csv(paths[2], index=False)
    return paths
