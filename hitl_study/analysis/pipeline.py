"""The whole analysis, from exported tables to OUT: statistics, table, sentences, figures, report.

Entry points: :func:`run_statistics` (numbers only, no files), :func:`analyze` (everything into a
directory) and :func:`run_analysis` (load files, then analyze; what the CLI calls).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from hitl_study import constants as C
from hitl_study.analysis import names as N
from hitl_study.atomic import check_replaceable, replace_dir_atomically
from hitl_study.analysis.anova import paired_posthoc, rm_anova
from hitl_study.analysis.binary import cochran_q, mcnemar_posthoc, overall_success, success_cells
from hitl_study.analysis.cells import metric_cells
from hitl_study.analysis import checks
from hitl_study.analysis.io import (StudyTables, leave_out_synthetic, load_tables,
                                   synthetic_participants)
from hitl_study.analysis.likert import friedman, likert_cells, wilcoxon_posthoc
from hitl_study.analysis.provenance import analysis_provenance
from hitl_study.analysis.spec import AnalysisSpec, load_spec, order_levels
from hitl_study.analysis.table import ResultsTable, build_table, write_table
from hitl_study.errors import UserInputError


@dataclass
class StudyStatistics:
    """Everything computed, before anything is written.

    Attributes
    ----------
    results : dict
        What goes into results.json (keys listed in :func:`run_statistics`).
    table : ResultsTable or None
        None when no table metric is in the data (a Likert-only analysis).
    cells : dict
        Metric name -> cell means (``participant, method, task, value, n_trials``); ``success`` and
        ``likert`` (with an ``item`` column) when analysed.
    methods, tasks : list of str
        Levels found in the trials, in spec order.
    trials : pandas.DataFrame or None
        The trials analysed (the figures count timed-out trials per cell from them).
    """

    results: dict
    table: ResultsTable | None
    cells: dict = field(default_factory=dict)
    methods: list[str] = field(default_factory=list)
    tasks: list[str] = field(default_factory=list)
    trials: pd.DataFrame | None = None


def _levels(tables: StudyTables, spec: AnalysisSpec) -> tuple[list[str], list[str]]:
    present = set(tables.trials[C.METHOD])
    if tables.scores is not None:
        present |= set(tables.scores[C.METHOD])
    methods = order_levels(present, spec.methods)
    tasks = order_levels(set(tables.trials[C.TASK]) - {C.ALL_TASKS}, spec.tasks)
    for key, wanted in (("focal", [spec.focal]), ("baselines", [b.method for b in spec.baselines])):
        missing = [m for m in wanted if m not in methods]
        if missing:
            raise UserInputError(
                f"method(s) {', '.join(missing)} not in the trials (methods found: "
                f"{', '.join(methods)})", key=key)
    return methods, tasks


def _collect_dropped(results: dict) -> list[dict]:
    """Flatten every test's dropped participants into ``{test, participant, reason}`` rows."""
    rows = []

    def visit(entry: dict) -> None:
        name = " ".join(str(entry[k]) for k in ("test", "metric", "item", "row") if entry.get(k))
        if entry.get("baseline"):
            name += f" {entry['focal']} vs {entry['baseline']}"
        for d in entry.get(N.DROPPED, []):
            rows.append({"test": name, C.PARTICIPANT: d[C.PARTICIPANT], N.REASON: d[N.REASON]})

    for section in ("anova", "posthoc"):
        for entries in results[section].values():
            for entry in entries if isinstance(entries, list) else [entries]:
                visit(entry)
    for section in ("cochran", "mcnemar", "friedman", "wilcoxon"):
        for entry in results[section]:
            visit(entry)
    overall = results.get("success_overall") or {}
    for entry in [overall.get("friedman"), *overall.get("wilcoxon", [])]:
        if entry:
            visit({**entry, "test": f"{entry['test']} success rate"})
    return rows


def synthetic_summary(tables: StudyTables) -> dict:
    """How many of the analysed participants are real and how many synthetic (simulated).

    Returns
    -------
    dict
        ``real`` and ``synthetic`` (counts of participants with such rows), ``participants``
        (the synthetic ones' ids) and ``total`` (distinct participants).
    """
    real, synthetic = synthetic_participants(tables)
    return {"real": len(real), "synthetic": len(synthetic), "participants": synthetic,
            "total": len(set(real) | set(synthetic))}


def check_against_spec(tables: StudyTables, spec: AnalysisSpec) -> None:
    """Checks of the data that need the spec (``tables.trials`` gets the spec's columns as numbers).

    Every trials column a metric sums must hold finite numbers (a column such as ``started_at``
    or one the export does not check is refused cell by cell), the success column 0 or 1, and the
    Likert items lie within the spec's ``min..max``.
    """
    rules = {column: checks.FINITE for metric in spec.metrics if metric.source == "trials"
             for column in metric.columns if column not in checks.TRIAL_RULES}
    if spec.success is not None:
        rules[spec.success.column] = checks.BINARY
    present = {c: r for c, r in rules.items() if c in tables.trials.columns}
    if present:
        tables.trials = checks.to_numbers(tables.trials, tables.origin("trials"), present)
    if spec.likert is not None and tables.scores is not None:
        likert = spec.likert
        checks.check_likert_range(tables.scores, tables.origin("scores"), likert.form,
                                  likert.items, likert.min, likert.max)


def run_statistics(tables: StudyTables, spec: AnalysisSpec) -> StudyStatistics:
    """Run every test of ``spec`` on the tables.

    Returns
    -------
    StudyStatistics
        ``results`` has the keys ``title, alpha, focal, baselines, methods, tasks, n_participants,
        participants, synthetic`` (see :func:`synthetic_summary`), ``skipped, notes, anova``
        (metric -> rm_anova result), ``posthoc`` (metric -> paired t entries), ``cochran,
        mcnemar`` (per task), ``success_overall`` (see :func:`binary.overall_success`),
        ``friedman, wilcoxon`` (Likert; lists), ``dropped`` (all tests' ``{test, participant,
        reason}``) and ``table`` (rows of the results table).
    """
    methods, tasks = _levels(tables, spec)
    baselines = [b.method for b in spec.baselines]
    check_against_spec(tables, spec)
    trials, scores = tables.trials, tables.scores
    results: dict = {"title": spec.title, "alpha": spec.alpha, "focal": spec.focal,
                     "baselines": baselines, "methods": methods, "tasks": tasks,
                     "n_participants": int(trials[C.PARTICIPANT].nunique()),
                     "participants": sorted(trials[C.PARTICIPANT].unique().tolist()),
                     "synthetic": synthetic_summary(tables),
                     N.SKIPPED: [], "notes": list(tables.notes), "anova": {}, "posthoc": {},
                     "cochran": [], "mcnemar": [], "success_overall": None, "friedman": [],
                     "wilcoxon": []}
    cells: dict = {}
    groups = []
    for metric in spec.metrics:
        mc = metric_cells(metric, trials, scores)
        if isinstance(mc, str):
            results[N.SKIPPED].append(mc)
            continue
        if mc.note:
            results["notes"].append(mc.note)
        m_tasks = order_levels(set(mc.cells[C.TASK]), spec.tasks)
        m_methods = [m for m in methods if m in set(mc.cells[C.METHOD])]
        cells[metric.name] = mc.cells
        anova = rm_anova(mc.cells, metric.name, m_methods, m_tasks)
        anova["columns"] = list(mc.columns)
        results["anova"][metric.name] = anova
        results["posthoc"][metric.name] = paired_posthoc(
            mc.cells, metric.name, spec.focal, [b for b in baselines if b in m_methods], m_tasks,
            metric.better, spec.correction, spec.alpha)
        if metric.table:
            groups.append((metric.name, metric.label, metric.decimals, mc.cells,
                           results["posthoc"][metric.name]))
    _success(spec, trials, methods, tasks, results, cells, groups)
    _likert(spec, scores, methods, results, cells)
    if not groups and not results["friedman"]:
        raise UserInputError("nothing to analyse: none of the spec's metrics is in the data "
                             f"({'; '.join(results[N.SKIPPED])})")
    table = build_table(spec, groups, tasks, methods) if groups else None
    if table is None:
        results[N.SKIPPED].append("results table: skipped, none of its metrics is in the data")
    results[N.DROPPED] = _collect_dropped(results)
    results["table"] = [] if table is None else json.loads(table.frame.to_json(orient="records"))
    return StudyStatistics(results, table, cells, methods, tasks, trials)


def _success(spec: AnalysisSpec, trials: pd.DataFrame, methods: list[str], tasks: list[str],
             results: dict, cells: dict, groups: list) -> None:
    """Per task Cochran's Q and McNemar (participant x trial blocks); overall per participant."""
    success = spec.success
    if success is None:
        return
    if success.column not in trials.columns:
        results[N.SKIPPED].append(f"{success.label}: skipped, column {success.column} absent "
                                  "from trials")
        return
    column, baselines = success.column, [b.method for b in spec.baselines]
    for row in tasks:
        results["cochran"].append(cochran_q(trials, column, methods, row, tasks))
        results["mcnemar"].extend(mcnemar_posthoc(trials, column, spec.focal, baselines, row,
                                                  tasks, spec.correction, spec.alpha))
    results["success_overall"] = overall_success(
        trials, column, methods, spec.focal, baselines, tasks, spec.wilcoxon, spec.correction,
        spec.alpha)
    cells["success"] = success_cells(trials, column)
    if success.table:
        groups.append(("success", success.label, success.decimals, cells["success"],
                       results["mcnemar"] + results["success_overall"]["wilcoxon"]))


def _likert(spec: AnalysisSpec, scores: pd.DataFrame | None, methods: list[str], results: dict,
            cells: dict) -> None:
    likert = spec.likert
    if likert is None:
        return
    if scores is None or not (scores[C.FORM] == likert.form).any():
        results[N.SKIPPED].append(f"Likert ({likert.form}): skipped, no such form in scores")
        return
    lc = likert_cells(scores, likert)
    if lc.empty:
        results[N.SKIPPED].append(f"Likert ({likert.form}): skipped, none of its items "
                                  f"({', '.join(likert.items)}) in scores")
        return
    cells["likert"] = lc
    baselines = [b.method for b in spec.baselines]
    l_methods = [m for m in methods if m in set(lc[C.METHOD])]
    for task in order_levels(set(lc[C.TASK]), spec.tasks):
        for item in [i for i in likert.items if i in set(lc[C.ITEM])]:
            results["friedman"].append(friedman(lc, item, task, l_methods))
            results["wilcoxon"].extend(wilcoxon_posthoc(
                lc, item, task, spec.focal, [b for b in baselines if b in l_methods],
                spec.wilcoxon, spec.correction, spec.alpha))


def analyze(tables: StudyTables, spec: AnalysisSpec, out: str | Path, progress: bool = False,
            spec_path: str | Path | None = None) -> StudyStatistics:
    """Run the statistics and write every output into ``out``.

    Writes ``results.json``, ``results.md``, ``table.md|tex|csv``, ``figures/*.png|svg|csv`` and
    ``report.html``.

    Parameters
    ----------
    tables : StudyTables
    spec : AnalysisSpec
    out : str or Path
        Output directory (created).
    progress : bool
        Show a rich progress bar on stderr.
    spec_path : str or Path, optional
        Where the spec came from (recorded in the provenance).

    Returns
    -------
    StudyStatistics
    """
    from rich.progress import Progress

    from hitl_study.analysis.report import write_outputs  # figures pull in matplotlib

    out = check_out_dir(out, tuple(tables.sources))
    # everything is written into a sibling and renamed into place: a killed run leaves the
    # previous complete output (or none), and no file of an earlier run survives. The sibling is
    # made first, so an OUT that cannot be written is said before the statistics run.
    with replace_dir_atomically(out, legacy_markers=(N.RESULTS_JSON,)) as work, \
            Progress(disable=not progress, transient=True) as bar:
        task = bar.add_task("statistics", total=3)
        stats = run_statistics(tables, spec)
        stats.results["provenance"] = analysis_provenance(tables, spec, spec_path)
        bar.update(task, advance=1, description="figures and report")
        write_outputs(stats, spec, work, lambda: bar.update(task, advance=1))
    return stats


def check_out_dir(out: str | Path, inputs: tuple[str | Path, ...] = ()) -> Path:
    """``out`` may be new, empty, or an earlier output of hitl-study (replaced as a whole).

    Parameters
    ----------
    out : str or Path
    inputs : tuple of str or Path
        The files analysed: ``out`` must not hold any of them (``--out`` = the export directory).

    Raises
    ------
    UserInputError
        ``out`` is a file, holds files hitl-study did not write, or holds an input.
    """
    out = Path(out)
    check_replaceable(out, legacy_markers=(N.RESULTS_JSON,))
    resolved = out.resolve()
    for source in inputs:
        if resolved in Path(source).resolve().parents:
            raise UserInputError(f"--out holds the input {Path(source).name}; analyze replaces "
                                 "--out as a whole, so give another directory", path=out)
    return out


def run_analysis(
    out: str | Path,
    data: str | Path | None = None,
    trials: str | Path | None = None,
    scores: str | Path | None = None,
    spec: str | Path | None = None,
    progress: bool = False,
    include_synthetic: bool = False,
) -> StudyStatistics:
    """Load an exported study (directory or files) and a spec, and :func:`analyze` it into ``out``.

    Everything is checked (spec, ``out``, every table value) before anything is written.
    ``include_synthetic`` keeps simulated participants (see :func:`io.load_tables`); the outputs
    then say so in a banner.
    """
    analysis_spec = load_spec(spec)
    check_out_dir(out)
    tables = load_tables(data=data, trials=trials, scores=scores, include_synthetic=True)
    check_out_dir(out, tuple(tables.sources))
    check_against_spec(tables, analysis_spec)  # every row is checked, synthetic ones too
    if not include_synthetic:
        tables = leave_out_synthetic(tables)
    return analyze(tables, analysis_spec, out, progress=progress, spec_path=spec)
