"""Figures a journal accepts: size, text that never overlaps, PDF, timeouts marked, star legends.

Every figure type is drawn from the bundled 12-participant example (``analysis/example.py``)
with the shipped spec, then rendered: the text boxes of tick labels, titles, axis labels, legend
rows and annotations (matplotlib's ``Text.get_window_extent`` with the canvas' renderer) must be
pairwise disjoint, and the radar's labels must not lie on its spokes or its outer circle.
"""

from __future__ import annotations

import itertools
import json
import struct
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import PathCollection
from matplotlib.colors import to_hex

from hitl_study import constants as C
from hitl_study.analysis import figure_style as style
from hitl_study.analysis import figures, radar
from hitl_study.analysis.io import load_tables
from hitl_study.analysis.pipeline import run_statistics
from hitl_study.analysis.report import draw_figures
from hitl_study.analysis.spec import load_spec

SHIPPED = Path(__file__).resolve().parents[2] / "analysis" / "user_study.yaml"
SIZES = [(7.0, 8.0), (3.5, 7.0)]  # a two-column and a one-column journal figure


def _spec(**figures_fields):
    spec = load_spec(SHIPPED)
    return spec.model_copy(update={"figures": spec.figures.model_copy(update=figures_fields)})


@pytest.fixture(scope="module")
def tables(example_export):
    return load_tables(data=example_export, include_synthetic=True)


@pytest.fixture(scope="module")
def stats(tables):
    return run_statistics(tables, load_spec(SHIPPED))


def _time_figure(stats, spec, draw=figures.draw_box):
    metric = spec.metric("completion_time")
    cells, notes = figures.time_cells(metric, stats.trials, spec)
    posthoc = stats.results["posthoc"]["completion_time"]
    return draw(cells, posthoc, metric.label, stats.tasks, stats.methods, spec,
                figures.timeout_label(stats.trials), notes)


def _drawn(kind: str, stats, spec):
    if kind == "box":
        return _time_figure(stats, spec)
    if kind == "bars":
        metric = spec.metric("mode_switches")
        return figures.draw_bars(stats.cells["mode_switches"],
                                 stats.results["posthoc"]["mode_switches"], metric.label,
                                 stats.tasks, stats.methods, spec)
    return radar.draw_radar(stats.cells["likert"], stats.results["wilcoxon"], stats.tasks,
                            stats.methods, spec)


def _texts(fig, spec):
    """Every drawn, non-empty text of a saved ``fig`` (its layout fixed as written) with its box
    in pixels (tick labels of ticks outside the view limits are not drawn and are left out)."""
    renderer = FigureCanvasAgg(fig).get_renderer()  # saving closed it: a canvas to measure on
    with style.styled(spec.figures):  # drawn as saving draws it; the layout stays as saved
        fig.draw_without_rendering()
    found = []
    for ax in fig.axes:
        if not ax.get_visible():
            continue
        for axis in (ax.xaxis, ax.yaxis) if ax.axison else ():  # axis("off"): none drawn
            low, high = sorted(axis.get_view_interval())
            for tick in axis.get_major_ticks():
                if tick.label1.get_visible() and low - 1e-9 <= tick.get_loc() <= high + 1e-9:
                    found.append(tick.label1)
            found.append(axis.label)
        found += [ax.title, ax._left_title, ax._right_title, *ax.texts]
        if ax.get_legend() is not None:
            found += [*ax.get_legend().get_texts(), ax.get_legend().get_title()]
    for legend in fig.legends:
        found += [*legend.get_texts(), legend.get_title()]
    found += fig.texts
    shown = [t for t in found if t.get_visible() and t.get_text().strip()]
    return [(t.get_text(), t.get_window_extent(renderer)) for t in shown]


def _overlaps(texts) -> list[tuple[str, str]]:
    pairs = []
    for (a, box_a), (b, box_b) in itertools.combinations(texts, 2):
        width = min(box_a.x1, box_b.x1) - max(box_a.x0, box_b.x0)
        height = min(box_a.y1, box_b.y1) - max(box_a.y0, box_b.y0)
        if width > 0.5 and height > 0.5:  # half a pixel: boxes that touch do not overlap
            pairs.append((a, b))
    return pairs


def _png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


@pytest.mark.parametrize("kind", ["box", "bars", "radar"])
@pytest.mark.parametrize("width, font_size", SIZES)
def test_no_text_overlaps_and_exact_size(stats, tmp_path, kind, width, font_size):
    spec = _spec(width=width, font_size=font_size, dpi=150)
    drawn = _drawn(kind, stats, spec)
    paths = figures.write_figure(drawn, tmp_path, kind, spec)
    texts = _texts(drawn.fig, spec)
    assert len(texts) > 20, [t for t, _ in texts]  # ticks, labels and the legend were found
    assert _overlaps(texts) == []
    inside = drawn.fig.bbox  # every text within the figure, nothing cut off at its edge
    for text, box in texts:
        assert box.x0 >= inside.x0 - 0.5 and box.x1 <= inside.x1 + 0.5, text
        assert box.y0 >= inside.y0 - 0.5 and box.y1 <= inside.y1 + 0.5, text
    png = next(p for p in paths if p.suffix == ".png")
    meta = json.loads((tmp_path / f"{kind}.json").read_text(encoding="utf-8"))
    assert meta["width_in"] == width
    assert _png_size(png) == (round(width * 150), round(meta["height_in"] * 150))


def test_radar_labels_clear_of_spokes_and_circle(stats, tmp_path):
    spec = _spec(formats=("png",))
    drawn = _drawn("radar", stats, spec)
    figures.write_figure(drawn, tmp_path, "radar", spec)
    renderer = FigureCanvasAgg(drawn.fig).get_renderer()
    drawn.fig.draw_without_rendering()
    likert = spec.likert
    n_items = len(spec.likert.items)
    panels = [a for a in drawn.fig.axes if a.get_visible() and a.axison]
    assert len(panels) == len(stats.tasks)
    for ax in panels:
        radial = [t.get_window_extent(renderer).padded(1.0) for t in ax.get_yticklabels()
                  if t.get_text()]  # a pixel of margin: a label touching a spoke is on it
        items = [t.get_window_extent(renderer).padded(1.0) for t in ax.texts]
        assert len(radial) == 3 and len(items) == n_items
        radii = np.linspace(likert.min, likert.max, 400)
        spokes = [ax.transData.transform(np.column_stack([np.full_like(radii, a), radii]))
                  for a in 2 * np.pi * np.arange(n_items) / n_items]
        circle = ax.transData.transform(np.column_stack(
            [np.linspace(0, 2 * np.pi, 2000), np.full(2000, likert.max)]))
        for box in radial:
            for spoke in spokes:
                assert not box.count_contains(spoke), "a radial label lies on a spoke"
        for box in items:
            assert not box.count_contains(circle), "an item name lies on the circle"
            for spoke in spokes:
                assert not box.count_contains(spoke), "an item name lies on a spoke"


def test_pdf_is_a_pdf_with_embedded_truetype(stats, tmp_path):
    spec = _spec(formats=("pdf",))
    paths = figures.write_figure(_drawn("box", stats, spec), tmp_path, "box", spec)
    pdf = (tmp_path / "box.pdf").read_bytes()
    assert tmp_path / "box.pdf" in paths and not (tmp_path / "box.png").exists()
    assert pdf.startswith(b"%PDF-") and pdf.rstrip().endswith(b"%%EOF") and len(pdf) > 1000
    assert b"/FontFile2" in pdf and b"/Type3" not in pdf  # TrueType embedded, no Type 3 fonts


@pytest.mark.parametrize("draw", [figures.draw_box, figures.draw_bars], ids=["box", "bars"])
def test_timeouts_are_hollow_and_flagged(stats, draw):
    spec = _spec()
    drawn = _time_figure(stats, spec, draw)
    trials = stats.trials
    counts = trials.groupby([C.PARTICIPANT, C.METHOD, C.TASK])[C.TIMED_OUT].sum()
    points = drawn.tables.get("points", drawn.data)  # a bar chart's points are a table of their own
    data = points.set_index([C.PARTICIPANT, C.METHOD, C.TASK])
    assert (data["n_timeouts"] == counts.reindex(data.index)).all()
    assert data["timed_out"].sum() == (counts > 0).sum() > 0
    ax = drawn.fig.axes[0]
    hollow = sum(len(c.get_offsets()) for c in ax.collections if isinstance(c, PathCollection)
                 and to_hex(c.get_facecolor()[0]) == "#ffffff")
    assert hollow == (counts > 0).sum()
    legend = drawn.meta["legend"]
    assert "hollow: the mean includes a timed-out trial (logged as 180\u00a0s)" in legend


def test_successful_trials_only(tables, stats):
    # completion_time: successful: the plot shows the trials the tests used, with their markers
    spec = load_spec(SHIPPED).model_copy(update={"completion_time": "successful"})
    only = run_statistics(tables, spec)
    drawn = _time_figure(only, spec)
    trials = stats.trials
    ok = trials[trials[C.SUCCESS] == 1]
    assert len(only.trials) == len(ok) < len(trials)
    expected = ok.groupby([C.PARTICIPANT, C.METHOD, C.TASK])[C.COMPLETION_TIME_S].mean()
    data = drawn.data.set_index([C.PARTICIPANT, C.METHOD, C.TASK])["value"]
    assert len(data) == len(expected) and data.to_numpy() == pytest.approx(
        expected.reindex(data.index).to_numpy())
    assert (drawn.data["n_timeouts"] == 0).all() and drawn.data["value"].max() < 180
    significant = [e for e in only.results["posthoc"]["completion_time"]
                   if e["row"] in only.tasks and e["p_adj"] is not None
                   and e["p_adj"] < spec.alpha]
    assert len(drawn.tables["markers"]) == len(significant) > 0
    assert f"successful trials only ({len(ok)} trials)" in drawn.meta["legend"]


def test_star_legend_on_every_annotated_figure(stats):
    spec = _spec()
    for kind in ("box", "bars", "radar"):
        drawn = _drawn(kind, stats, spec)
        legend = drawn.meta["legend"]
        for row in ("* p < .05", "** p < .01", "*** p < .001"):
            assert row in legend, (kind, legend)
        assert not any(t.get_text() for ax in drawn.fig.axes for t in [ax.title]
                       if "p <" in t.get_text()), kind  # no title claims a star level
        if kind != "radar":  # the test named from the post-hoc entries, the spec's correction
            assert "brackets: HITL-D vs a baseline (paired t, Holm)" in legend
    bonferroni = _spec().model_copy(update={"correction": "bonferroni"})
    assert "brackets: HITL-D vs a baseline (paired t, Bonferroni)" in \
        _drawn("bars", stats, bonferroni).meta["legend"]
    legend = _drawn("radar", stats, spec).meta["legend"]
    assert "* HITL-D better than Point-and-Go (Wilcoxon signed-rank, Holm)" in legend
    assert "† HITL-D better than Cartesian (Wilcoxon signed-rank, Holm)" in legend


def test_star_levels():
    assert style.stars(0.0004, 0.05) == "***" and style.stars(0.004, 0.05) == "**"
    assert style.stars(0.04, 0.05) == "*" and style.stars(0.06, 0.05) == ""
    assert style.stars(0.004, 0.001) == ""
    assert style.star_legend(0.01) == ["** p < .01", "*** p < .001"]  # no * level below .01
    assert style.star_legend(0.005) == ["** p < .005", "*** p < .001"]


def test_radar_marks_name_their_baseline(stats):
    spec = _spec()
    marks = radar.radar_marks(stats.results["wilcoxon"], spec)
    entry = next(e for e in stats.results["wilcoxon"] if e["significant"])
    row = marks[(marks["row"] == entry["row"]) & (marks["item"] == entry["item"])
                & (marks["baseline"] == entry["baseline"])].iloc[0]
    symbol = "*" if entry["baseline"] == "point_and_go" else "†"
    assert row["marker"] == symbol * len(style.stars(entry["p_adj"], spec.alpha))
    assert (marks.loc[~marks["significant"], "marker"] == "").all()


def test_error_bars_ci95_against_r():
    # R's own example (?t.test, the sleep data): t.test(extra ~ group, data = sleep, paired =
    # TRUE) prints t = -4.0621, df = 9, p-value = 0.002833, 95 percent confidence interval
    # -2.4598858 -0.7001142, mean difference -1.58 (group 1 - group 2). The paired interval is the
    # one-sample t interval of the differences; here group 2 - group 1, so the signs flip.
    differences = pd.Series([1.2, 2.4, 1.3, 1.3, 0.0, 1.0, 1.8, 0.8, 4.6, 1.4])
    spread = style.error_bars(differences)
    assert spread["mean"] - spread["ci95"] == pytest.approx(0.7001142, abs=1e-7)
    assert spread["mean"] + spread["ci95"] == pytest.approx(2.4598858, abs=1e-7)
    assert spread["sd"] == pytest.approx(1.2299955, abs=1e-7)  # R: sd(d)
    assert spread["se"] == pytest.approx(spread["sd"] / np.sqrt(10))
    assert np.isnan(style.error_bars(pd.Series([3.0]))["ci95"])


def test_bars_draw_the_chosen_error(stats):
    spec = _spec(error_bars="ci95")
    drawn = _drawn("bars", stats, spec)
    data = drawn.data
    assert set(data["error"]) == {"ci95"}
    assert (data["error_high"] - data["mean"]).to_numpy() == pytest.approx(data["ci95"].to_numpy())
    ax = drawn.fig.axes[0]
    whiskers = [c for c in ax.collections if c.__class__.__name__ == "LineCollection"]
    spans = sorted(abs(seg[1][1] - seg[0][1]) for c in whiskers for seg in c.get_segments())
    assert spans == pytest.approx(sorted(2 * data["ci95"].to_numpy()))
    assert "bar: mean; whiskers: 95 % CI over participants" in drawn.meta["legend"]


def test_palette_default_and_custom(stats):
    drawn = _drawn("bars", stats, _spec())
    assert to_hex(drawn.fig.axes[0].patches[0].get_facecolor()) == style.OKABE_ITO[0].lower()
    mine = ("#112233", "#445566", "#778899")
    drawn = _drawn("bars", stats, _spec(palette=mine))
    assert drawn.meta["colors"] == dict(zip(stats.methods, mine))
    assert to_hex(drawn.fig.axes[0].patches[0].get_facecolor()) == mine[0]


def test_report_embeds_and_pdf_only(stats, tmp_path):
    spec = _spec(formats=("pdf",), boxplots=("completion_time",), bars=None, radar=False)
    drawn = draw_figures(stats, spec, tmp_path)
    caption, paths = drawn[0]
    assert [p.name for p in paths] == ["completion_time_box.csv", "completion_time_box_markers.csv",
                                       "completion_time_box.json", "completion_time_box.pdf"]
    assert "hollow: the mean includes a timed-out trial" in caption and "* p < .05" in caption


def test_a_rerun_writes_the_same_files(stats, tmp_path):
    spec = _spec(dpi=100)
    for run in ("a", "b"):
        (tmp_path / run).mkdir()
        figures.write_figure(_drawn("radar", stats, spec), tmp_path / run, "radar", spec)
    names = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert names == ["radar.csv", "radar.json", "radar.pdf", "radar.png", "radar.svg",
                     "radar_markers.csv"]
    for name in names:  # no dates, no random SVG ids
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name
