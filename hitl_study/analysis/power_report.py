"""Outputs of a power analysis: power.json, power.csv, power.html and the power-curve figure.

Everything is written into a sibling directory and renamed into place as a whole
(:func:`hitl_study.atomic.replace_dir_atomically`), so a killed run leaves the previous complete
output or none. The figure is saved with the CSV of what it plots.
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from hitl_study.analysis import names as N
from hitl_study.analysis.power import KEY_FIELDS, TARGET_POWER, PowerResult
from hitl_study.atomic import replace_dir_atomically
from hitl_study.csv_safe import write_csv

#: The label every output of ``--simulate`` carries: the pilot is the simulator, not people.
MODEL_BASED = ("model-based estimate: the pilot is simulated participants (hitl-study simulate), "
               "not people; its effects and variances are the simulator's")

TEMPLATE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{{ title }}</title>
<style>
body { font-family: sans-serif; max-width: 80rem; margin: 1.5rem auto; padding: 0 1rem; color: #222; }
table { border-collapse: collapse; margin: .6rem 0; font-size: .8rem; }
th, td { border-bottom: 1px solid #ccc; padding: .2rem .4rem; text-align: right; }
th:first-child, td:first-child { text-align: left; }
.muted { color: #555; font-size: .85rem; } .reached { font-weight: bold; }
.banner { background: #fde2e1; border: 2px solid #b3261e; color: #5c0f0a; padding: .6rem .8rem;
          font-weight: bold; }
figure svg, figure img { max-width: 100%; height: auto; }
</style></head><body>
<h1>{{ title }}</h1>
{% if banner %}<p class="banner" role="alert">{{ banner }}</p>{% endif %}
<p>{{ summary }}</p>
{% if notes %}<ul class="muted">{% for n in notes %}<li>{{ n }}</li>{% endfor %}</ul>{% endif %}
{% if excluded %}<p>Excluded from the pilot (the spec's <code>exclude</code>):</p><ul>
{% for e in excluded %}<li>{{ e.participant }}: {{ e.reason }}</li>{% endfor %}</ul>{% endif %}
<h2>Power per effect</h2>
<p class="muted">Share of simulated studies in which the test is significant (post-hoc tests:
adjusted p below alpha and in the focal method's favour), with its Wilson 95 % interval. Bold:
at least {{ target }}.</p>
<table><tr><th>Measure</th><th>Test</th><th>Effect</th><th>Row</th>
{% for n in ns %}<th>n = {{ n }}</th>{% endfor %}<th>smallest n &ge; {{ target }}</th></tr>
{% for r in table %}<tr><td>{{ r.measure }}</td><td>{{ r.test }}</td><td>{{ r.effect }}</td>
<td>{{ r.row }}</td>{% for c in r.cells %}<td{% if c.reached %} class="reached"{% endif %}>
{{ c.text }}</td>{% endfor %}<td>{{ r.smallest }}</td></tr>{% endfor %}</table>
<h2>Power curves</h2>
<figure>{{ figure }}<figcaption class="muted">Power against n per effect (data:
figures/power_curve.csv); the dashed line is {{ target }}.</figcaption></figure>
<h2>Model</h2>
<table>{% for k, v in model %}<tr><td>{{ k }}</td><td><code>{{ v }}</code></td></tr>{% endfor %}</table>
</body></html>
"""


def _table_rows(frame: pd.DataFrame, smallest: pd.DataFrame, ns: list[int]) -> list[dict]:
    rows = []
    lookup = {tuple(r[k] for k in KEY_FIELDS): r[N.SMALLEST_N] for r in smallest.to_dict("records")}
    for key, group in frame.groupby(list(KEY_FIELDS), sort=False, dropna=False):
        by_n = group.set_index(N.N)
        cells = [{"text": f"{by_n.at[n, N.POWER]:.2f} [{by_n.at[n, N.CI_LOW]:.2f}, "
                          f"{by_n.at[n, N.CI_HIGH]:.2f}]",
                  "reached": by_n.at[n, N.POWER] >= TARGET_POWER} for n in ns]
        found = lookup.get(key)
        rows.append({**dict(zip(KEY_FIELDS, key)), "cells": cells,
                     "smallest": "not reached" if found is None or pd.isna(found) else int(found)})
    return rows


def draw_power_curves(frame: pd.DataFrame, out: Path) -> list[Path]:
    """One panel per measure, one line per effect; PNG, SVG and the CSV of the lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    measures = list(dict.fromkeys(frame["measure"]))
    columns = min(3, len(measures))
    rows = -(-len(measures) // columns)
    fig, axes = plt.subplots(rows, columns, figsize=(5.2 * columns, 3.4 * rows), squeeze=False)
    for ax, measure in zip(axes.flat, measures):
        sub = frame[frame["measure"] == measure]
        for (test, effect, row), line in sub.groupby(["test", "effect", "row"], sort=False):
            label = effect if row == N.OVERALL and test == "rm_anova" else f"{effect} ({row})"
            ax.plot(line[N.N], line[N.POWER], marker="o", markersize=3, linewidth=1, label=label)
        ax.axhline(TARGET_POWER, color="#555", linestyle="--", linewidth=0.8)
        ax.set(title=measure, xlabel="participants (n)", ylabel="power", ylim=(0, 1.02))
        ax.legend(fontsize=5.5, loc="lower right")
    for ax in list(axes.flat)[len(measures):]:
        ax.set_visible(False)
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    with plt.rc_context({"svg.fonttype": "none"}):
        for fmt in ("png", "svg"):
            path = out / f"{N.POWER_CURVE}.{fmt}"
            fig.savefig(path, format=fmt, dpi=110, bbox_inches="tight",
                        metadata={"Date": None} if fmt == "svg" else None)
            paths.append(path)
    plt.close(fig)
    write_csv(frame[[*KEY_FIELDS, N.N, N.POWER, N.CI_LOW, N.CI_HIGH]], out / f"{N.POWER_CURVE}.csv")
    return [*paths, out / f"{N.POWER_CURVE}.csv"]


def write_power_outputs(result: PowerResult, document: dict, out: Path) -> list[Path]:
    """Write power.json (``document`` plus ``power`` and ``smallest_n``), power.csv, the figure
    and power.html into ``out``, replaced as a whole.

    Returns
    -------
    list of Path
        The files written (their final paths).
    """
    import jinja2
    from markupsafe import Markup

    frame = pd.DataFrame(result.rows)
    smallest = pd.DataFrame(result.smallest_n)
    ns = sorted(set(frame[N.N]))
    full = {**document, N.POWER: json.loads(frame.to_json(orient="records")),
            N.SMALLEST_N: json.loads(smallest.to_json(orient="records"))}
    with replace_dir_atomically(out, legacy_markers=(N.POWER_JSON,)) as work:
        (work / N.POWER_JSON).write_text(json.dumps(full, indent=2, allow_nan=False),
                                         encoding="utf-8")
        write_csv(frame, work / N.POWER_CSV)
        figures = draw_power_curves(frame, work / N.FIGURES_DIR)
        svg = (work / N.FIGURES_DIR / f"{N.POWER_CURVE}.svg").read_text(encoding="utf-8")
        page = jinja2.Template(TEMPLATE, autoescape=True).render(
            title=document["title"], banner=document.get("label"), summary=document["summary"],
            notes=document["notes"], excluded=document.get(N.EXCLUDED, []), ns=ns, target=TARGET_POWER,
            table=_table_rows(frame, smallest, ns), figure=Markup(svg[svg.find("<svg"):]),
            model=[(k, json.dumps(v)) for k, v in document["model"].items()])
        (work / N.POWER_HTML).write_text(page, encoding="utf-8")
    names = [N.POWER_JSON, N.POWER_CSV, N.POWER_HTML]
    return [out / name for name in names] + [out / N.FIGURES_DIR / p.name for p in figures]
