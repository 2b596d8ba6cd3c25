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
from hitl_study.analysis.binary import cochran_q, mcnemar_posthoc, overall_success, success_cells
from hitl_study.analysis.cells import metric_cells
from hitl_study.analysis import checks
from hitl_study.analysis.exclusions import apply_exclusions, check_exclusions
from hitl_study.analysis.io import (StudyTables, leave_out_synthetic, load_tables,
                                   synthetic_participants)
from hitl_study.analysis.descriptives import descriptives
from hitl_study.analysis.footnotes import assumption_footnotes, likert_groups
from hitl_study.analysis.likert import friedman, likert_cells, wilcoxon_posthoc
from hitl_study.analysis.metric_tests import MetricData, metric_tests
from hitl_study.analysis.provenance import analysis_provenance
from hitl_study.analysis.spec import AnalysisSpec, load_spec, order_levels
from hitl_study.analysis.spec_protocol import (check_tables_against_protocol, protocol_hash_note,
                                               spec_from_protocol)
from hitl_study.analysis.table import ResultsTable, TableGroup, build_table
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
    likert_table : ResultsTable or None
        The Likert items' median [IQR] table (``likert_table: true`` and Likert data).
    descriptives : pandas.DataFrame or None
        ``names.DESCRIPTIVE_COLUMNS`` per metric x method x task (see :mod:`descriptives`).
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
    likert_table: ResultsTable | None = None
    descriptives: pd.DataFrame | None = None
    #: the trials the completion-time metrics averaged (``completion_time``), for the figures
    trials: pd.DataFrame | None = None


def study_levels(tables: StudyTables, spec: AnalysisSpec) -> tuple[list[str], list[str]]:
    """Methods and tasks of the data in spec order; the focal method and baselines must be there."""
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

    for section in ("anova", "posthoc", "rank_tests"):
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
        reason}``), ``excluded`` (the spec's ``exclude`` entries: ``{participant, reason,
        in_data}``, dropped before every test), ``table`` (rows of the results table) and
        ``likert_table`` (its rows, or ``[]``).
    """
    tables, excluded = apply_exclusions(tables, spec)
    methods, tasks = study_levels(tables, spec)
    baselines = [b.method for b in spec.baselines]
    check_against_spec(tables, spec)
    trials, scores = tables.trials, tables.scores
    results: dict = {"title": spec.title, "alpha": spec.alpha, "focal": spec.focal,
                     "baselines": baselines, "methods": methods, "tasks": tasks,
                     "n_participants": int(trials[C.PARTICIPANT].nunique()),
                     "participants": sorted(trials[C.PARTICIPANT].unique().tolist()),
                     "synthetic": synthetic_summary(tables), N.EXCLUDED: excluded,
                     N.SKIPPED: [], "notes": list(tables.notes), "anova": {}, "posthoc": {},
                     "cochran": [], "mcnemar": [], "success_overall": None, "friedman": [],
                     "wilcoxon": [], "rank_tests": {}, "assumptions": {}, "tests": {},
                     "completion_time": {"trials": spec.completion_time, "failed_dropped": 0}}
    cells: dict = {}
    groups: list[TableGroup] = []
    timed = _timed_trials(spec, trials, results)
    _metrics(spec, trials, scores, timed, methods, results, cells, groups)
    _success(spec, trials, methods, tasks, results, cells, groups)
    _likert(spec, scores, methods, results, cells)
    if not groups and not results["friedman"]:
        raise UserInputError("nothing to analyse: none of the spec's metrics is in the data "
                             f"({'; '.join(results[N.SKIPPED])})")
    table = build_table(spec, groups, tasks, methods) if groups else None
    if table is None:
        results[N.SKIPPED].append("results table: skipped, none of its metrics is in the data")
    else:
        table.footnotes = assumption_footnotes(results, spec, [g.name for g in groups])
    likert = _likert_table(spec, results, cells, methods)
    results[N.DROPPED] = _collect_dropped(results)
    results["table"] = [] if table is None else json.loads(table.frame.to_json(orient="records"))
    results["likert_table"] = [] if likert is None else json.loads(
        likert.frame.to_json(orient="records"))
    metric_tasks = {name: order_levels(set(c[C.TASK]), spec.tasks) for name, c in cells.items()
                    if name != "likert"}
    described = descriptives({k: v for k, v in cells.items() if k != "likert"}, methods,
                             metric_tasks)
    return StudyStatistics(results, table, cells, methods, tasks, likert, described, timed)


def _metrics(spec: AnalysisSpec, trials: pd.DataFrame, scores: pd.DataFrame | None,
             timed: pd.DataFrame, methods: list[str], results: dict, cells: dict,
             groups: list) -> None:
    """Each continuous metric's cells and its ``test`` family (:func:`metric_tests.metric_tests`).

    ``timed`` are the trials the completion-time metrics average (:func:`_timed_trials`).
    """
    for metric in spec.metrics:
        uses_time = metric.source == "trials" and C.COMPLETION_TIME_S in metric.columns
        mc = metric_cells(metric, timed if uses_time else trials, scores)
        if isinstance(mc, str):
            results[N.SKIPPED].append(mc)
            continue
        if mc.note:
            results["notes"].append(mc.note)
        m_tasks = order_levels(set(mc.cells[C.TASK]), spec.tasks)
        m_methods = [m for m in methods if m in set(mc.cells[C.METHOD])]
        cells[metric.name] = mc.cells
        out = metric_tests(MetricData(metric, mc.cells, m_methods, m_tasks, spec))
        if "anova" in out:
            results["anova"][metric.name] = {**out["anova"], "columns": list(mc.columns)}
        if "rank_tests" in out:
            results["rank_tests"][metric.name] = out["rank_tests"]
        results["posthoc"][metric.name] = out["posthoc"]
        results["assumptions"][metric.name] = out["assumptions"]
        results["tests"][metric.name] = metric.test
        if metric.table:
            groups.append(TableGroup(metric.name, metric.label, metric.decimals, mc.cells,
                                     out["posthoc"], metric.summary))


def _timed_trials(spec: AnalysisSpec, trials: pd.DataFrame, results: dict) -> pd.DataFrame:
    """The trials completion-time metrics average: all, or (``successful``) the successful ones."""
    if spec.completion_time == "all":
        return trials
    column = spec.success.column if spec.success is not None else C.SUCCESS
    if column not in trials.columns:
        raise UserInputError(f"completion_time: successful needs the success column {column!r}, "
                             "which the trials lack", key="completion_time")
    failed = trials[column].fillna(0) < 0.5  # a trial without a recorded success is not one
    results["completion_time"]["failed_dropped"] = int(failed.sum())
    results["notes"].append(
        f"completion time: successful trials only ({int(failed.sum())} failed or unrecorded "
        "trials dropped before averaging); participants then lacking a method x task cell are "
        "excluded listwise from its RM ANOVA (listed under dropped participants)")
    return trials[~failed]


def _likert_table(spec: AnalysisSpec, results: dict, cells: dict,
                  methods: list[str]) -> ResultsTable | None:
    """The Likert items' median [IQR] table, when the spec asks for it and there are items."""
    if not spec.likert_table or "likert" not in cells:
        return None
    lc = cells["likert"]
    tasks = order_levels(set(lc[C.TASK]), spec.tasks)
    l_methods = [m for m in methods if m in set(lc[C.METHOD])]
    return build_table(spec, likert_groups(lc, results["wilcoxon"], spec), tasks, l_methods,
                       overall=False, tests="Wilcoxon signed-rank per item and task")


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
        groups.append(TableGroup("success", success.label, success.decimals, cells["success"],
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

    Writes ``results.json``, ``results.md``, ``table.md|tex|csv`` (``likert_table.md|tex|csv``
    with ``likert_table: true``), ``descriptives.csv``, ``figures/*.png|svg|csv`` and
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


def resolve_spec(spec: str | Path | None, protocol: str | Path | None) -> AnalysisSpec:
    """The spec file's (or the default) spec; with a protocol, the protocol's with the file's keys
    on top (docs/analysis.md, "Spec from the protocol")."""
    if protocol is None:
        return load_spec(spec)
    return spec_from_protocol(protocol, spec)


def run_analysis(
    out: str | Path,
    data: str | Path | None = None,
    trials: str | Path | None = None,
    scores: str | Path | None = None,
    spec: str | Path | None = None,
    progress: bool = False,
    include_synthetic: bool = False,
    protocol: str | Path | None = None,
) -> StudyStatistics:
    """Load an exported study (directory or files) and a spec, and :func:`analyze` it into ``out``.

    Everything is checked (spec, ``out``, every table value) before anything is written.
    ``include_synthetic`` keeps simulated participants (see :func:`io.load_tables`); the outputs
    then say so in a banner. ``protocol`` gives the methods, tasks, focal method and baselines
    (:func:`spec_protocol.spec_from_protocol`; what ``spec`` sets wins) and every method and task
    of the data must be the protocol's.
    """
    analysis_spec = resolve_spec(spec, protocol)
    check_out_dir(out)
    tables = load_tables(data=data, trials=trials, scores=scores, include_synthetic=True)
    check_out_dir(out, tuple(tables.sources))
    if protocol is not None:
        check_tables_against_protocol(tables, analysis_spec, protocol)
        note = protocol_hash_note(tables, protocol)
        tables.notes.extend([note] if note else [])
    check_against_spec(tables, analysis_spec)  # every row is checked, synthetic ones too
    check_exclusions(tables, analysis_spec, spec)
    if not include_synthetic:
        tables = leave_out_synthetic(tables)
    return analyze(tables, analysis_spec, out, progress=progress, spec_path=spec)
