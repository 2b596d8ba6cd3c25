"""The test families a continuous metric can have (``test:`` of a metric in the spec).

- ``rm_anova``: two-way RM ANOVA (Greenhouse-Geisser), paired t post-hoc tests.
- ``friedman``: Friedman across methods within each task and Overall (a participant's mean over
  the tasks), Wilcoxon signed-rank post-hoc tests in the same rows. No task effect or interaction
  is tested: Friedman has one factor.
- ``art_anova``: aligned rank transform ANOVA (method, task, method x task), Wilcoxon signed-rank
  post-hoc tests per row (ARTool's ART-C contrasts are not implemented).

Whatever the test, the metric's parametric assumptions are reported (:mod:`assumptions`), so a
reader sees why a rank test was chosen.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import pandas as pd

from hitl_study import constants as C
from hitl_study.analysis import names as N
from hitl_study.analysis.anova import paired_posthoc, rm_anova
from hitl_study.analysis.art import art_anova
from hitl_study.analysis.assumptions import assumptions
from hitl_study.analysis.cells import row_values
from hitl_study.analysis.likert import friedman, wilcoxon_posthoc
from hitl_study.analysis.spec import AnalysisSpec, MetricSpec


@dataclass(frozen=True)
class MetricData:
    """One metric's cell means and the levels and settings its tests use."""

    metric: MetricSpec
    cells: pd.DataFrame
    methods: list[str]
    tasks: list[str]
    spec: AnalysisSpec

    @property
    def baselines(self) -> list[str]:
        return [b.method for b in self.spec.baselines if b.method in self.methods]


def row_frame(data: MetricData) -> pd.DataFrame:
    """Per-participant values per row (each task and Overall) in the layout the rank tests read.

    Returns
    -------
    pandas.DataFrame
        ``participant, method, task (the row), item (the metric name), value``.
    """
    frames = []
    for row in [*data.tasks, N.OVERALL]:
        for method in data.methods:
            values = row_values(data.cells, method, row, data.tasks)
            frames.append(pd.DataFrame({C.PARTICIPANT: values.index, C.METHOD: method,
                                        C.TASK: row, C.ITEM: data.metric.name,
                                        N.VALUE: values.to_numpy()}))
    return pd.concat(frames, ignore_index=True)


def _wilcoxon_rows(data: MetricData, long: pd.DataFrame) -> list[dict]:
    spec, name = data.spec, data.metric.name
    entries = []
    for row in [*data.tasks, N.OVERALL]:
        for entry in wilcoxon_posthoc(long, name, row, spec.focal, data.baselines, spec.wilcoxon,
                                      spec.correction, spec.alpha):
            # rbc > 0 means focal higher; "better" follows the metric's direction
            better = entry["rbc"] is not None and (entry["rbc"] < 0 if data.metric.better ==
                                                    "lower" else entry["rbc"] > 0)
            significant = better and entry["p_adj"] is not None and entry["p_adj"] < spec.alpha
            entry.pop(C.ITEM)  # the rank tests' layout needs it; the entry names the metric
            entries.append({**entry, "metric": name, "better": bool(better),
                            "significant": bool(significant)})
    return entries


def _rm_anova(data: MetricData) -> dict:
    anova = rm_anova(data.cells, data.metric.name, data.methods, data.tasks, data.spec.alpha)
    posthoc = paired_posthoc(data.cells, data.metric.name, data.spec.focal, data.baselines,
                             data.tasks, data.metric.better, data.spec.correction, data.spec.alpha)
    return {"anova": anova, "posthoc": posthoc}


def _friedman(data: MetricData) -> dict:
    long = row_frame(data)
    rows = []
    for row in [*data.tasks, N.OVERALL]:
        entry = friedman(long, data.metric.name, row, data.methods)
        entry.pop(C.ITEM)
        rows.append({**entry, "metric": data.metric.name})
    return {"rank_tests": rows, "posthoc": _wilcoxon_rows(data, long)}


def _art_anova(data: MetricData) -> dict:
    anova = art_anova(data.cells, data.metric.name, data.methods, data.tasks)
    return {"anova": anova, "posthoc": _wilcoxon_rows(data, row_frame(data))}


TESTS: dict[str, Callable[[MetricData], dict]] = {
    "rm_anova": _rm_anova, "friedman": _friedman, "art_anova": _art_anova}


def metric_tests(data: MetricData) -> dict:
    """Run the metric's ``test`` family and its assumption checks.

    Returns
    -------
    dict
        ``anova`` (rm_anova / art_anova omnibus, see :func:`anova.rm_anova`; absent for
        friedman), ``rank_tests`` (friedman: one :func:`likert.friedman` entry per row, with
        ``metric`` in place of ``item``), ``posthoc`` (paired t entries for rm_anova, Wilcoxon entries otherwise) and
        ``assumptions`` (see :func:`assumptions.assumptions`, of the parametric RM ANOVA).
    """
    out = TESTS[data.metric.test](data)
    parametric = out.get("anova") if data.metric.test == "rm_anova" else rm_anova(
        data.cells, data.metric.name, data.methods, data.tasks, data.spec.alpha)
    out["assumptions"] = assumptions(data.cells, parametric)
    return out
