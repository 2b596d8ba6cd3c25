"""How the analysis figures look and are written: palette, font, size, formats, significance stars.

Every figure is drawn at its final size (``figures.width`` inches wide, its height set by the
figure's own aspect) with matplotlib's constrained layout, and saved without cropping, so a PNG
is exactly ``width * dpi`` pixels wide and text is ``font_size`` points when the figure is placed
at 100 %. PDF and SVG keep text as text (TrueType fonts embedded in PDF, which journals ask for;
Type 3 fonts are refused by many submission systems).
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from scipy import stats as sps  # noqa: E402

from hitl_study.analysis.apa import short  # noqa: E402
from hitl_study.analysis.cells import mean_se  # noqa: E402
from hitl_study.analysis.spec import FiguresSpec  # noqa: E402

#: Okabe, M. & Ito, K. (2008), Color Universal Design: how to make figures and presentations that
#: are friendly to colorblind people (the palette also in Wong, B. (2011), Points of view: Color
#: blindness, Nature Methods 8, 441). Black, its first colour there, goes last: medians, brackets
#: and error bars are black. Yellow, low in contrast on white, comes second to last.
OKABE_ITO = ("#E69F00", "#56B4E9", "#009E73", "#0072B2", "#D55E00", "#CC79A7", "#F0E442",
             "#000000")
#: matplotlib's ``tableau-colorblind10`` style (Tableau's Color Blind 10 palette).
TABLEAU_COLORBLIND10 = ("#006BA4", "#FF800E", "#ABABAB", "#595959", "#5F9ED1", "#C85200",
                        "#898989", "#A2C8EC", "#FFBC79", "#CFCFCF")
PALETTES = {"okabe_ito": OKABE_ITO, "tableau_colorblind10": TABLEAU_COLORBLIND10}

#: Star levels: (marker, upper bound of p). ``*`` stands for p below alpha.
STAR_BOUNDS = (("***", 0.001), ("**", 0.01))
ERROR_LABELS = {"se": "±1 SE", "sd": "±1 SD", "ci95": "95 % CI"}
CORRECTION_LABELS = {"holm": "Holm", "bonferroni": "Bonferroni", "none": "unadjusted"}
TEST_LABELS = {"paired_t": "paired t", "wilcoxon": "Wilcoxon signed-rank"}
LEGEND_CHARS = 30  # a legend row beside the axes is wrapped to this many characters
CHAR_WIDTH = 0.6   # a character's width in font sizes (DejaVu Sans, lower case and digits ~0.55)


def palette(figures: FiguresSpec) -> tuple[str, ...]:
    """The colours of ``figures.palette`` (a name of :data:`PALETTES` or the spec's own list)."""
    named = PALETTES.get(figures.palette) if isinstance(figures.palette, str) else None
    return named or tuple(figures.palette)


def color(figures: FiguresSpec, index: int) -> str:
    """Colour of the ``index``-th method (the palette repeats when there are more methods)."""
    colours = palette(figures)
    return colours[index % len(colours)]


def rc_params(figures: FiguresSpec) -> dict:
    """matplotlib settings of every analysis figure: one font size for every text."""
    size = figures.font_size
    return {"font.size": size, "axes.titlesize": size, "axes.labelsize": size,
            "xtick.labelsize": size, "ytick.labelsize": size, "legend.fontsize": size,
            "legend.title_fontsize": size, "figure.titlesize": size,
            "pdf.fonttype": 42, "ps.fonttype": 42, "svg.fonttype": "none",
            "svg.hashsalt": "hitl-study",  # fixed SVG ids: a rerun writes the same file
            "savefig.dpi": figures.dpi}


def styled(figures: FiguresSpec):
    """A context in which a figure is drawn: every text created inside gets ``font_size``."""
    return plt.rc_context(rc_params(figures))


def new_figure(figures: FiguresSpec, aspect: float, nrows: int = 1, ncols: int = 1,
               **subplot_kw):
    """A figure ``figures.width`` inches wide and ``aspect`` times as high, constrained layout.

    Returns
    -------
    (matplotlib.figure.Figure, numpy.ndarray of Axes)
        The axes as a 2-D array (``squeeze=False``).
    """
    with styled(figures):
        fig, axes = plt.subplots(nrows, ncols, figsize=(figures.width, figures.width * aspect),
                                 dpi=figures.dpi, layout="constrained", squeeze=False,
                                 subplot_kw=subplot_kw or None)
    for ax in axes.flat:  # ticks are made as they are drawn, maybe outside styled(): fix their size
        ax.tick_params(labelsize=figures.font_size)
    return fig, axes


def save(fig, out: Path, stem: str, figures: FiguresSpec) -> list[Path]:
    """Write ``fig`` as ``<stem>.<format>`` for each of ``figures.formats``, then close it.

    The figure is not cropped (no ``bbox_inches="tight"``): its size is the spec's. The layout is
    computed at the figure's dpi and then fixed, so every format has the same layout and the
    layout, most of a figure's drawing time, is not redone per format. Dates are left out of SVG
    and PDF metadata so that reruns write the same files. The figure's layout stays fixed
    afterwards (its texts can be measured as saved).
    """
    metadata = {"svg": {"Date": None}, "pdf": {"CreationDate": None, "ModDate": None}}
    paths = []
    with styled(figures):
        # constrained layout refines on each pass (a radar's panels still move by 2 % of the
        # width on the second): two passes, then the layout is fixed for every format
        fig.draw_without_rendering()
        fig.draw_without_rendering()
        fig.set_layout_engine("none")
        for fmt in figures.formats:
            path = out / f"{stem}.{fmt}"
            fig.savefig(path, format=fmt, dpi=figures.dpi, metadata=metadata.get(fmt))
            paths.append(path)
    plt.close(fig)
    return paths


def stars(p: float | None, alpha: float) -> str:
    """``***``/``**``/``*`` for p below .001/.01/alpha, else ``""`` (never above alpha)."""
    if p is None or not p < alpha:
        return ""
    return next((marker for marker, bound in STAR_BOUNDS if p < bound), "*")


def star_legend(alpha: float) -> list[str]:
    """The star levels a figure can show, e.g. ``["* p < .05", "** p < .01", "*** p < .001"]``.

    A level whose bound is not below alpha cannot occur and is left out (alpha .01: no ``*``).
    """
    levels = (("*", alpha, alpha > STAR_BOUNDS[1][1]),
              ("**", min(STAR_BOUNDS[1][1], alpha), alpha > STAR_BOUNDS[0][1]),
              ("***", min(STAR_BOUNDS[0][1], alpha), True))
    return [f"{marker} p < {short(bound)}" for marker, bound, possible in levels if possible]


def error_bars(values: pd.Series) -> dict:
    """Mean and spread of per-participant values: the numbers behind every kind of error bar.

    Returns
    -------
    dict
        ``mean, sd, se, ci95, n``: SD with ddof 1, SE = SD / sqrt(n), ``ci95`` = the half width of
        the t-based 95 % confidence interval of the mean, t(.975, n - 1) * SE (NaN for n < 2).
    """
    mean, se, n = mean_se(values)
    sd = float(values.dropna().std(ddof=1)) if n > 1 else float("nan")
    ci95 = float(sps.t.ppf(0.975, n - 1) * se) if n > 1 else float("nan")
    return {"mean": mean, "sd": sd, "se": se, "ci95": ci95, "n": n}


def text_only_handle():
    """A legend handle that draws nothing, for legend rows that are text (star levels, notes)."""
    return plt.Line2D([], [], linestyle="none", marker=None)


def test_label(entries: list[dict]) -> str:
    """How a legend names the post-hoc test of ``entries`` (their ``test``): ``paired t``, ..."""
    names = sorted({e["test"] for e in entries if e.get("test")})
    return " / ".join(TEST_LABELS.get(name, name) for name in names)


def wrap_legend(text: str, chars: int = LEGEND_CHARS) -> str:
    """A legend row wrapped to ``chars`` characters per line (words are never split)."""
    return textwrap.fill(text, max(chars, 12), break_long_words=False)


def chars_in(inches: float, figures: FiguresSpec) -> int:
    """About how many characters of ``figures.font_size`` fit into ``inches``."""
    return int(inches * 72 / (figures.font_size * CHAR_WIDTH))


def finite_max(values) -> float:
    """Largest finite value of ``values`` (0.0 when there is none)."""
    array = np.asarray(values, dtype=float)
    array = array[np.isfinite(array)]
    return float(array.max()) if array.size else 0.0
