"""Write the analysis outputs into OUT, ending with a self-contained report.html.

The report embeds SVG figures inline (PNG as base64 when SVG is not drawn), so it works offline as
one file.
"""

from __future__ import annotations

import base64
import html
import json
from collections.abc import Callable
from pathlib import Path

import jinja2
import pandas as pd
from markupsafe import Markup

from hitl_study import constants as C
from hitl_study.analysis import apa, figures, radar
from hitl_study.analysis import names as N
from hitl_study.analysis.sentences import (anova_sentences, likert_sentences, results_markdown,
                                           success_sentences, synthetic_banner)
from hitl_study.analysis.spec import AnalysisSpec
from hitl_study.analysis.footnotes import normality_text
from hitl_study.analysis.table import write_table

HTML_WRAP = {"bold": "<b>{}</b>", "underline": "<u>{}</u>", "italic": "<i>{}</i>"}

TEMPLATE = jinja2.Template("""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{{ title }}</title>
<style>
body { font-family: sans-serif; max-width: 72rem; margin: 1.5rem auto; padding: 0 1rem; color: #222; }
table { border-collapse: collapse; margin: .6rem 0; font-size: .85rem; }
th, td { border-bottom: 1px solid #ccc; padding: .2rem .5rem; text-align: right; }
th:first-child, td:first-child { text-align: left; }
.legend, .muted { color: #555; font-size: .85rem; }
figure { margin: 1rem 0; } figure svg, figure img { max-width: 100%; height: auto; }
li { margin: .15rem 0; }
.banner { background: #fde2e1; border: 2px solid #b3261e; color: #5c0f0a; padding: .6rem .8rem;
          font-weight: bold; }
</style></head><body>
<h1>{{ title }}</h1>
{% if banner %}<p class="banner" role="alert">{{ banner }}</p>{% endif %}
<p>{{ summary }}</p>
{% if notes %}<ul class="muted">{% for n in notes %}<li>{{ n }}</li>{% endfor %}</ul>{% endif %}
{% if table_html %}<h2>Results table</h2>
{{ table_html }}
<p class="legend">{{ legend }}</p>
{% for f in footnotes %}<p class="legend">{{ f }}</p>{% endfor %}{% endif %}
{% if likert_html %}<h2>Likert items</h2>
{{ likert_html }}
<p class="legend">{{ likert_legend }}</p>{% endif %}
{% if assumptions %}<h2>Assumptions of the RM ANOVA</h2>
<table><tr><th>Metric</th><th>Test used</th><th>Effect</th><th>Mauchly W</th><th>p</th><th>ε (GG)</th></tr>
{% for a in assumptions %}<tr><td>{{ a.metric }}</td><td>{{ a.test }}</td><td>{{ a.effect }}</td><td>{{ a.W }}</td><td>{{ a.p }}</td><td>{{ a.eps }}</td></tr>{% endfor %}
</table>
<ul class="muted">{% for n in normality %}<li>{{ n }}</li>{% endfor %}</ul>{% endif %}
{% if descriptives %}<h2>Descriptives</h2>
<p class="muted">Per-participant cell values (each participant's mean over a cell's trials); the
same numbers, unrounded, are in descriptives.csv.</p>
<table><tr><th>Metric</th><th>Method</th><th>Task</th><th>n</th><th>Mean</th><th>SD</th><th>SE</th>
<th>Median</th><th>Q1</th><th>Q3</th><th>Min</th><th>Max</th></tr>
{% for d in descriptives %}<tr>{% for v in d %}<td>{{ v }}</td>{% endfor %}</tr>{% endfor %}
</table>{% endif %}
<h2>Statistical tests</h2>
{% for heading, lines in sections %}<h3>{{ heading }}</h3><ul>{% for l in lines %}<li>{{ l }}</li>{% endfor %}</ul>{% endfor %}
<h2>Figures</h2>
{% for caption, body, files in figures %}<figure>{{ body }}<figcaption class="muted">{{ caption }}
{% if files %}Files:{% for fmt, href in files %} <a href="{{ href }}">{{ fmt }}</a>{% endfor %}.{% endif %}
</figcaption></figure>{% endfor %}
<h2>Excluded participants</h2>
{% if excluded %}<table><tr><th>Participant</th><th>Reason</th></tr>
{% for e in excluded %}<tr><td>{{ e.participant }}</td><td>{{ e.reason }}</td></tr>{% endfor %}
</table>{% else %}<p>None: the spec excludes no one.</p>{% endif %}
<h2>Dropped participants</h2>
{% if dropped %}<table><tr><th>Participant</th><th>Test</th><th>Reason</th></tr>
{% for d in dropped %}<tr><td>{{ d.participant }}</td><td>{{ d.test }}</td><td>{{ d.reason }}</td></tr>{% endfor %}
</table>{% else %}<p>None: every test used every participant.</p>{% endif %}
<h2>Provenance</h2>
<table>{% for k, v in provenance %}<tr><td>{{ k }}</td><td><code>{{ v }}</code></td></tr>{% endfor %}</table>
</body></html>
""", autoescape=True)


def table_html(table) -> str:
    """A :class:`~hitl_study.analysis.table.ResultsTable` as an HTML ``<table>`` (grouped headers, marks)."""
    cells = {(r.row, r.metric, r.method): r for r in table.frame.itertuples(index=False)}
    labels = {r.method: r.method_label for r in table.frame.itertuples()}
    k = len(table.methods)
    head1 = "<th></th>" + "".join(f'<th colspan="{k}" style="text-align:center">{html.escape(label)}</th>'
                                  for _, label in table.groups)
    head2 = "<th>Task</th>" + "".join(f"<th>{html.escape(labels[m])}</th>"
                                      for _ in table.groups for m in table.methods)
    body = []
    for row in table.rows:
        first = cells[(row, table.groups[0][0], table.methods[0])].row_label
        tds = []
        for g, _ in table.groups:
            for m in table.methods:
                c = cells[(row, g, m)]
                text = html.escape(c.cell)
                for mark in filter(None, c.marks.split(";")):
                    text = HTML_WRAP[mark].format(text)
                tds.append(f"<td>{text}</td>")
        body.append(f"<tr><td>{html.escape(first)}</td>{''.join(tds)}</tr>")
    return f"<table><tr>{head1}</tr><tr>{head2}</tr>{''.join(body)}</table>"


def _embed(paths: list[Path]) -> str:
    if not paths:  # a figure with nothing to plot: its caption says why
        return ""
    svg = next((p for p in paths if p.suffix == ".svg"), None)
    if svg is not None:
        text = svg.read_text(encoding="utf-8")
        return text[text.index("<svg"):]
    png = next((p for p in paths if p.suffix == ".png"), None)
    if png is None:  # PDF only: a PDF cannot be shown inline
        pdf = next(p for p in paths if p.suffix == ".pdf")
        return f"<p>{html.escape(pdf.name)} (PDF only: not shown here)</p>"
    data = base64.b64encode(png.read_bytes()).decode("ascii")
    return f'<img alt="{png.stem}" src="data:image/png;base64,{data}">'


def _metric_figure(stats, spec: AnalysisSpec, name: str, kind: str,
                   out: Path) -> tuple[str, list[Path]]:
    """A box plot or bar chart of one metric; a time metric's cells count their timeouts.

    A figure with nothing to plot (``completion_time: successful`` and no successful trial) is a
    caption saying so, without files.
    """
    metric, draw, stem, what = spec.metric(name), *METRIC_FIGURES[kind]
    cells, posthoc = stats.cells[name], stats.results["posthoc"][name]
    notes, hollow = [], None
    if figures.is_time(metric) and stats.trials is not None:
        cells, notes = figures.time_cells(metric, stats.trials, spec)
        if (cells[N.N_TIMEOUTS].fillna(0) > 0).any():
            hollow = figures.timeout_label(stats.trials)
    if cells.empty:
        return f"{metric.label}: no figure ({'; '.join(notes)}).", []
    tasks = [t for t in stats.tasks if t in set(cells[C.TASK])] or sorted(set(cells[C.TASK]))
    drawn = draw(cells, posthoc, metric.label, tasks, stats.methods, spec, hollow, notes)
    caption = f"{metric.label}: {what} " + "; ".join(drawn.meta["legend"][len(stats.methods):])
    return caption + ".", figures.write_figure(drawn, out, f"{name}_{stem}", spec)


#: kind -> (drawing function, file stem suffix, caption start)
METRIC_FIGURES = {
    "box": (figures.draw_box, "box", "box plots of per-participant means per task and method, "
            "points = participants;"),
    "bars": (figures.draw_bars, "bars", "mean per method and task, points = participants;"),
}


def draw_figures(stats, spec: AnalysisSpec, out: Path) -> list[tuple[str, list[Path]]]:
    """Draw every figure the spec asks for (and the data allows) into ``out``.

    Each figure is written as its images (``spec.figures.formats``), the CSV of what it plots,
    the CSV of its markers and a JSON of its settings and legend (:func:`figures.write_figure`).

    Returns
    -------
    list of (caption, paths)
    """
    out.mkdir(parents=True, exist_ok=True)
    drawn = [_metric_figure(stats, spec, name, "box", out)
             for name in spec.figures.boxplots if name in stats.cells]
    if spec.figures.bars and spec.figures.bars in stats.cells:
        drawn.append(_metric_figure(stats, spec, spec.figures.bars, "bars", out))
    if spec.figures.radar and "likert" in stats.cells:
        cells = stats.cells["likert"]
        tasks = [t.id for t in spec.tasks if t.id in set(cells[C.TASK])] or sorted(set(cells[C.TASK]))
        methods = [m for m in stats.methods if m in set(cells[C.METHOD])]
        figure = radar.draw_radar(cells, stats.results["wilcoxon"], tasks, methods, spec)
        caption = (f"Likert items ({spec.likert.min:g}..{spec.likert.max:g}): means per task, one "
                   f"polygon per method; " + "; ".join(figure.meta["legend"][len(methods):]))
        drawn.append((caption + ".", figures.write_figure(figure, out, "likert_radar", spec)))
    return drawn


def assumption_rows(results: dict, spec: AnalysisSpec) -> tuple[list[dict], list[str]]:
    """The report's assumption table (one row per metric x effect) and its normality lines."""
    rows, normality = [], []
    for name, checks in results.get("assumptions", {}).items():
        label = spec.metric(name).label
        for e in checks["sphericity"]:
            rows.append({"metric": label, "test": results["tests"][name], "effect": e[N.EFFECT],
                         "W": apa.bounded(e["mauchly_W"], 3), "p": apa.bounded(e["mauchly_p"], 3),
                         "eps": apa.bounded(e["eps"], 3)})
        normality.append(f"{label}: {normality_text(checks['normality'])}.")
    return rows, normality


def descriptive_rows(stats, spec: AnalysisSpec) -> list[list[str]]:
    """The rows of descriptives.csv as the report shows them: labels, and each metric's decimals."""
    if stats.descriptives is None:
        return []
    decimals = {m.name: m.decimals for m in spec.metrics}
    labels = {m.name: m.label for m in spec.metrics}
    if spec.success is not None:
        decimals["success"], labels["success"] = spec.success.decimals, spec.success.label
    rows = []
    for rec in stats.descriptives.to_dict("records"):
        places = decimals.get(rec["metric"], 2)
        numbers = [f"{rec[k]:.{places}f}" if pd.notna(rec[k]) else "-"
                   for k in ("mean", "sd", "se", "median", "q1", "q3", "min", "max")]
        rows.append([labels.get(rec["metric"], rec["metric"]), spec.method_label(rec["method"]),
                     spec.task_label(rec["task"]), str(int(rec["n"])), *numbers])
    return rows


def _figure_files(paths: list[Path], out: Path) -> list[tuple[str, str]]:
    """(format, link relative to the report) of a figure's image files, for its caption."""
    return [(p.suffix[1:].upper(), p.relative_to(out).as_posix()) for p in paths
            if p.suffix in (".png", ".svg", ".pdf")]


def _provenance_rows(prov: dict) -> list[tuple[str, str]]:
    rows = [("protocol hash", prov.get("protocol_hash") or "not given (no provenance.json)"),
            ("analysed at", prov["analysed_at"]), ("python", prov["python"]),
            ("spec", f"{prov['spec_path'] or 'built-in default'} {prov['spec_sha256'] or ''}")]
    rows += [(f"input {path}", sha) for path, sha in prov["inputs"].items()]
    rows += [(f"version {k}", v or "not installed") for k, v in prov["versions"].items()]
    rows += [(f"data: {k}", json.dumps(v) if not isinstance(v, str) else v)
             for k, v in prov["data"].items() if k != "protocol_hash"]
    return rows


def write_outputs(stats, spec: AnalysisSpec, out: Path,
                  tick: Callable[[], None] = lambda: None) -> list[Path]:
    """Write results.json, results.md, the table files (and the Likert table's), descriptives.csv,
    figures and report.html into ``out``."""
    results = stats.results
    (out / N.RESULTS_JSON).write_text(json.dumps(results, indent=2, ensure_ascii=False,
                                                 allow_nan=False), encoding="utf-8")
    written = [out / N.RESULTS_JSON]
    if stats.table is not None:
        written += write_table(stats.table, out, banner=synthetic_banner(results))
    if stats.likert_table is not None:
        written += write_table(stats.likert_table, out, banner=synthetic_banner(results),
                               stem=N.LIKERT_TABLE_STEM)
    if stats.descriptives is not None:
        stats.descriptives.to_csv(out / N.DESCRIPTIVES_CSV, index=False)
        written.append(out / N.DESCRIPTIVES_CSV)
    (out / N.RESULTS_MD).write_text(results_markdown(results, spec), encoding="utf-8")
    written.append(out / N.RESULTS_MD)
    drawn = draw_figures(stats, spec, out / N.FIGURES_DIR)
    tick()
    sections = anova_sentences(results, spec)
    if results["cochran"] or results.get("success_overall"):
        sections.append(("Success", success_sentences(results, spec)))
    if results["friedman"]:
        w = spec.wilcoxon
        sections.append((f"Likert items (Wilcoxon: method = {w.method}, zero_method = "
                         f"{w.zero_method}, continuity correction = {w.correction})",
                         likert_sentences(results, spec)))
    summary = (f"{results['n_participants']} participants; methods: "
               f"{', '.join(spec.method_label(m) for m in results['methods'])}; tasks: "
               f"{', '.join(spec.task_label(t) for t in results['tasks'])}; "
               f"α = {apa.short(spec.alpha)}; focal method {spec.method_label(spec.focal)}.")
    assumptions, normality = assumption_rows(results, spec)
    likert = stats.likert_table
    page = TEMPLATE.render(
        title=spec.title, banner=synthetic_banner(results), summary=summary, notes=results[N.SKIPPED] + results["notes"],
        table_html=Markup(table_html(stats.table)) if stats.table is not None else "",
        legend=stats.table.legend if stats.table is not None else "",
        footnotes=stats.table.footnotes if stats.table is not None else [],
        likert_html=Markup(table_html(likert)) if likert is not None else "",
        likert_legend=likert.legend if likert is not None else "",
        assumptions=assumptions, normality=normality,
        sections=sections, dropped=results[N.DROPPED], excluded=results.get(N.EXCLUDED, []),
        descriptives=descriptive_rows(stats, spec),
        figures=[(caption, Markup(_embed(paths)), _figure_files(paths, out))
                 for caption, paths in drawn],
        provenance=_provenance_rows(results["provenance"]))
    (out / N.REPORT_HTML).write_text(page, encoding="utf-8")
    tick()
    return [*written, *(p for _, paths in drawn for p in paths), out / N.REPORT_HTML]
