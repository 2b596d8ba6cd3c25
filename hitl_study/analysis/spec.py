"""Analysis specifications: which metrics, which tests, alpha, the focal method and its baselines.

A spec is a YAML file validated by :class:`AnalysisSpec` (unknown keys are errors that name the file,
line and key). ``AnalysisSpec()`` with no arguments *is* the HITL-D study's analysis; the shipped
``analysis/user_study.yaml`` spells the same values out.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Literal

from pydantic import Field, field_validator, model_validator

from hitl_study import constants as C
from hitl_study.config import StrictModel, load_yaml_model
from hitl_study.errors import echo

Mark = Literal["bold", "underline", "italic"]
Direction = Literal["lower", "higher"]
Summary = Literal["mean_se", "mean_sd", "median_iqr"]
MetricTest = Literal["rm_anova", "friedman", "art_anova"]

LIKERT_ITEMS = ("Confidence", "Easier", "Independence", "Intuitive", "Precision", "Predictable", "Undo")


class Level(StrictModel):
    """A factor level: the id used in the data and the label shown in tables and figures."""

    id: str = Field(min_length=1)
    label: str = Field(min_length=1)


class Baseline(StrictModel):
    """A method the focal method is compared with, and the table mark for "significantly better"."""

    method: str = Field(min_length=1)
    mark: Mark


class MetricSpec(StrictModel):
    """A continuous metric: an omnibus test across method x task and post-hoc tests.

    ``source: trials`` sums ``columns`` per trial (columns absent from the data are skipped, said
    once); ``source: scores`` takes the ``score`` of ``form``/``scale`` rows. ``summary`` is what
    its table cells show (mean ± SE, mean ± SD or median [Q1, Q3]); ``test`` is the family:
    ``rm_anova`` (+ paired t), ``friedman`` (per task and Overall, + Wilcoxon) or ``art_anova``
    (aligned rank transform, + Wilcoxon); see :mod:`hitl_study.analysis.metric_tests`.
    """

    name: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_]+$")
    label: str = Field(min_length=1)
    source: Literal["trials", "scores"]
    columns: tuple[str, ...] = ()
    form: str | None = None
    scale: str | None = None
    better: Direction = "lower"
    decimals: int = Field(default=1, ge=0, le=6)
    table: bool = True
    summary: Summary = "mean_se"
    test: MetricTest = "rm_anova"

    @model_validator(mode="after")
    def _check_source(self) -> MetricSpec:
        if self.source == "trials" and not self.columns:
            raise ValueError(f"metric {self.name!r}: source 'trials' needs 'columns'")
        if self.source == "scores" and (self.form is None or self.scale is None):
            raise ValueError(f"metric {self.name!r}: source 'scores' needs 'form' and 'scale'")
        return self


class SuccessSpec(StrictModel):
    """Binary success per trial: Cochran's Q over methods, exact McNemar post-hoc tests."""

    column: str = C.SUCCESS
    label: str = "Success rate (%)"
    decimals: int = Field(default=1, ge=0, le=6)
    table: bool = True


class LikertSpec(StrictModel):
    """Likert items of one form: Friedman omnibus, Wilcoxon signed-rank post-hoc tests."""

    form: str = "likert_teleop"
    items: tuple[str, ...] = Field(default=LIKERT_ITEMS, min_length=1)
    min: float = 1
    max: float = 7

    @model_validator(mode="after")
    def _check_range(self) -> LikertSpec:
        if not self.min < self.max:
            raise ValueError(f"likert: min ({self.min}) must be below max ({self.max})")
        return self


class WilcoxonSpec(StrictModel):
    """How :func:`scipy.stats.wilcoxon` is called; written into every Wilcoxon result.

    The defaults match R's ``wilcox.test`` on tied data (normal approximation with continuity
    correction, zero differences dropped), the usual case for Likert items.
    """

    method: Literal["exact", "asymptotic", "auto"] = "asymptotic"
    zero_method: Literal["wilcox", "pratt", "zsplit"] = "wilcox"
    correction: bool = True


class Exclusion(StrictModel):
    """A participant left out of every test, and why (said in the report and results.json)."""

    participant: str = Field(min_length=1)
    reason: str = Field(min_length=1)


#: The named palettes (their colours: hitl_study.analysis.figure_style.PALETTES).
PALETTE_NAMES = ("okabe_ito", "tableau_colorblind10")
_HEX_COLOR = re.compile(r"#[0-9A-Fa-f]{6}")


class FiguresSpec(StrictModel):
    """Which figures to draw and how they look (docs/analysis.md, "Figures").

    ``width`` is in inches (each figure's height follows from its own aspect), ``font_size`` in
    points, ``palette`` a named colour-blind-safe palette or a list of ``#rrggbb`` colours (one per
    method, in the order of ``methods``). ``error_bars`` of the bar chart: ``se``, ``sd`` or
    ``ci95`` (t-based 95 % CI of the mean). The completion-time plots show the trials the tests
    use (``AnalysisSpec.completion_time``).
    """

    formats: tuple[Literal["png", "svg", "pdf"], ...] = Field(default=("png", "svg", "pdf"),
                                                              min_length=1)
    dpi: int = Field(default=300, ge=30, le=600)
    width: float = Field(default=7.0, ge=2.5, le=12.0)
    font_size: float = Field(default=8.0, ge=5.0, le=14.0)
    palette: str | tuple[str, ...] = "okabe_ito"
    radar: bool = True
    boxplots: tuple[str, ...] = ("completion_time", "nasa_tlx")
    bars: str | None = "mode_switches"
    error_bars: Literal["se", "sd", "ci95"] = "sd"

    @field_validator("formats")
    @classmethod
    def _unique_formats(cls, formats: tuple[str, ...]) -> tuple[str, ...]:
        repeated = sorted({f for f in formats if formats.count(f) > 1})
        if repeated:  # each would be written twice under the same name
            raise ValueError(f"each format once, {repeated} repeats")
        return formats

    @field_validator("palette", mode="before")
    @classmethod
    def _check_palette(cls, palette: object) -> object:
        # checked before pydantic's union, whose errors name its internal branches, not the key
        if isinstance(palette, str):
            if palette not in PALETTE_NAMES:
                raise ValueError(f"expected one of {', '.join(PALETTE_NAMES)} or a list of "
                                 f"#rrggbb colours, got {echo(palette)}")
            return palette
        if not isinstance(palette, (list, tuple)) or not palette:
            raise ValueError("expected a palette name or a non-empty list of #rrggbb colours, "
                             f"got {echo(palette)}")
        bad = [c for c in palette if not (isinstance(c, str) and _HEX_COLOR.fullmatch(c))]
        if bad:
            raise ValueError(f"expected #rrggbb colours, got {echo(bad[0])}")
        lowered = [c.lower() for c in palette]
        repeated = sorted({c for c in lowered if lowered.count(c) > 1})
        if repeated:  # two methods drawn in one colour could not be told apart
            raise ValueError(f"each colour once, {repeated} repeats")
        return tuple(palette)


def _levels(*pairs: tuple[str, str]) -> tuple[Level, ...]:
    return tuple(Level(id=i, label=label) for i, label in pairs)


DEFAULT_METRICS = (
    MetricSpec(name="completion_time", label="Completion time (s)", source="trials",
               columns=(C.COMPLETION_TIME_S,), better="lower", decimals=1),
    MetricSpec(name="nasa_tlx", label="NASA-TLX (/100)", source="scores", form="nasa_tlx",
               scale=C.TLX_RAW, better="lower", decimals=1),
    MetricSpec(name="resets", label="Resets per trial", source="trials",
               columns=(C.RESETS_REQUIRED, C.RESETS_REQUESTED), better="lower", decimals=2),
    MetricSpec(name="mode_switches", label="Mode switches per trial", source="trials",
               columns=(C.MODE_SWITCHES,), better="lower", decimals=1, table=False),
)


class AnalysisSpec(StrictModel):
    """The whole analysis of a study. Defaults reproduce the HITL-D study (focal HITL-D, alpha .05).

    Methods and tasks list the data ids in display order with their labels; ids found in the data
    but not listed are appended with their id as label. ``completion_time: successful`` drops failed
    trials before the cells of every trials metric summing ``completion_time_s`` are averaged
    (participants then lacking a cell leave that metric's RM ANOVA listwise, and are listed);
    ``likert_table`` adds the Likert items' median [IQR] table.
    """

    title: str = "HITL-D user study, stage 1"
    alpha: float = Field(default=0.05, gt=0, lt=1)
    focal: str = "hitl_d"
    methods: tuple[Level, ...] = _levels(
        ("cartesian", "Cartesian"), ("point_and_go", "Point-and-Go"), ("hitl_d", "HITL-D"))
    tasks: tuple[Level, ...] = _levels(
        ("unstack", "Unstack Cubes"), ("screwdriver", "Screwdriver"), ("shape_match", "Shape Match"),
        (C.ALL_TASKS, "All tasks"))
    baselines: tuple[Baseline, ...] = (
        Baseline(method="point_and_go", mark="bold"), Baseline(method="cartesian", mark="underline"))
    correction: Literal["holm", "bonferroni", "none"] = "holm"
    metrics: tuple[MetricSpec, ...] = DEFAULT_METRICS
    completion_time: Literal["all", "successful"] = "all"
    likert_table: bool = False
    success: SuccessSpec | None = SuccessSpec()
    likert: LikertSpec | None = LikertSpec()
    wilcoxon: WilcoxonSpec = WilcoxonSpec()
    figures: FiguresSpec = FiguresSpec()
    exclude: tuple[Exclusion, ...] = ()

    @model_validator(mode="after")
    def _check_references(self) -> AnalysisSpec:
        names = [m.name for m in self.metrics]
        if len(set(names)) != len(names):
            raise ValueError(f"metric names must be unique, got {names}")
        for key, levels in (("methods", self.methods), ("tasks", self.tasks)):
            for what in ("id", "label"):
                values = [getattr(level, what) for level in levels]
                repeated = sorted({v for v in values if values.count(v) > 1})
                if repeated:  # a repeated id is ambiguous; a repeated label, in the table
                    raise ValueError(f"{key}: each {what} must be unique, {repeated} repeats")
        baselines = [b.method for b in self.baselines]
        if not baselines:
            raise ValueError("at least one baseline is needed")
        if self.focal in baselines:
            raise ValueError(f"the focal method {self.focal!r} cannot also be a baseline")
        if len(set(baselines)) != len(baselines):
            raise ValueError(f"baselines must be unique, got {baselines}")
        marks = [b.mark for b in self.baselines]
        if len(set(marks)) != len(marks):
            raise ValueError(f"each baseline needs its own mark, got {marks}")
        excluded = [e.participant for e in self.exclude]
        if len(set(excluded)) != len(excluded):
            raise ValueError(f"exclude: each participant once, got {excluded}")
        for ref in (*self.figures.boxplots, *([self.figures.bars] if self.figures.bars else [])):
            if ref not in names:
                raise ValueError(f"figures refer to metric {ref!r}, which is not in metrics {names}")
        return self

    def method_label(self, method: str) -> str:
        """Display label of a method id (the id itself when the spec does not list it)."""
        return next((m.label for m in self.methods if m.id == method), method)

    def task_label(self, task: str) -> str:
        """Display label of a task id (the id itself when the spec does not list it)."""
        return next((t.label for t in self.tasks if t.id == task), task)

    def metric(self, name: str) -> MetricSpec:
        """The metric called ``name``."""
        return next(m for m in self.metrics if m.name == name)


def order_levels(present: list[str] | set[str], listed: tuple[Level, ...]) -> list[str]:
    """Ids in ``present`` ordered as the spec lists them, unlisted ones appended in sorted order."""
    present = set(present)
    ordered = [level.id for level in listed if level.id in present]
    return ordered + sorted(present - set(ordered))


def load_spec(path: str | Path | None) -> AnalysisSpec:
    """Read an analysis spec YAML file, or return the default (HITL-D study) spec for ``None``.

    Raises
    ------
    UserInputError
        Missing file, bad YAML or a schema violation, naming the file, line and key.
    """
    if path is None:
        return AnalysisSpec()
    return load_yaml_model(path, AnalysisSpec)
