"""The generative model of a power analysis: fitted to a pilot, simulated for any number of people.

Per continuous measure (each spec metric, each Likert item): a linear mixed model with a random
intercept per participant and fixed effects method x task (treatment coding, the first method and
task are the reference) plus the position of the method in the participant's order (a period
effect), fitted with :class:`statsmodels.regression.mixed_linear_model.MixedLM` (REML) on the
values the analysis averages (trials, or one score per block). Success: a logistic model of
method x task, the cell's logit from its success count with 0.5 added to successes and failures
(the saturated logistic fit, kept finite when a cell is all success). docs/power.md says why.

``effect_scale`` multiplies every method/task fixed effect (not the intercept, nor the period
effects): cell = intercept + scale x (cell - intercept), on the logit scale for success.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field, replace

import numpy as np
import pandas as pd

from hitl_study import constants as C
from hitl_study.analysis import names as N
from hitl_study.analysis.cells import CELL_KEYS
from hitl_study.analysis.spec import AnalysisSpec
from hitl_study.study.counterbalance import method_order

CONTINUOUS, BINARY, ORDINAL = "continuous", "binary", "ordinal"


@dataclass(frozen=True)
class MeasureModel:
    """How one measure is simulated.

    Attributes
    ----------
    name : str
        Metric name, ``success``, or the Likert item.
    kind : {"continuous", "binary", "ordinal"}
        Ordinal values are rounded and clipped to ``bounds`` (Likert items).
    cells : numpy.ndarray
        (methods, tasks) fixed-effect cell values (logits for binary), at the first order position.
    period : numpy.ndarray
        Offset of each order position (0 for the first; zeros for binary).
    sd_participant, sd_residual : float
        Random-intercept and residual standard deviations (0 and unused for binary).
    per_cell : int
        Values per participant x method x task (trials per block; 1 for scores).
    bounds : tuple of float, optional
        Ordinal range.
    """

    name: str
    kind: str
    cells: np.ndarray
    period: np.ndarray
    sd_participant: float = 0.0
    sd_residual: float = 0.0
    per_cell: int = 1
    bounds: tuple[float, float] | None = None

    def scaled(self, scale: float) -> MeasureModel:
        """The model with its method/task effects multiplied by ``scale``."""
        base = self.cells[0, 0]
        return replace(self, cells=base + scale * (self.cells - base))


@dataclass(frozen=True)
class StudyModel:
    """Every measure's model and the design: methods, tasks, counterbalancing.

    ``metrics`` are continuous metrics by spec name, ``likert`` the items, ``success`` the binary.
    """

    methods: tuple[str, ...]
    tasks: tuple[str, ...]
    scheme: str = "balanced-latin-square"
    scheme_seed: int = 0
    metrics: dict = field(default_factory=dict)
    likert: dict = field(default_factory=dict)
    success: MeasureModel | None = None
    notes: tuple[str, ...] = ()

    def scaled(self, scale: float) -> StudyModel:
        """Every measure's effects multiplied by ``scale`` (see :meth:`MeasureModel.scaled`)."""
        return replace(self, metrics={k: m.scaled(scale) for k, m in self.metrics.items()},
                       likert={k: m.scaled(scale) for k, m in self.likert.items()},
                       success=None if self.success is None else self.success.scaled(scale))

    def positions(self, n: int) -> np.ndarray:
        """(n, methods) 0-based position of each method in participant k's counterbalanced order."""
        out = np.empty((n, len(self.methods)), dtype=int)
        for k in range(n):
            order, _ = method_order(list(self.methods), self.scheme, k, self.scheme_seed)
            out[k] = [order.index(m) for m in self.methods]
        return out


def _design(rows: pd.DataFrame, methods: list[str], tasks: list[str],
            n_positions: int) -> np.ndarray:
    """Treatment-coded design: intercept, methods, tasks, method x task, order positions."""
    m = pd.Categorical(rows[C.METHOD], categories=methods).codes
    t = pd.Categorical(rows[C.TASK], categories=tasks).codes
    columns = [np.ones(len(rows))]
    columns += [(m == i).astype(float) for i in range(1, len(methods))]
    columns += [(t == j).astype(float) for j in range(1, len(tasks))]
    columns += [((m == i) & (t == j)).astype(float) for i in range(1, len(methods))
                for j in range(1, len(tasks))]
    if n_positions > 1:
        position = rows[C.ORDER_POSITION].to_numpy(dtype=float).astype(int) - 1
        columns += [(position == p).astype(float) for p in range(1, n_positions)]
    return np.column_stack(columns)


def _cell_values(params: np.ndarray, methods: list[str], tasks: list[str]) -> np.ndarray:
    grid = pd.DataFrame([(m, t) for m in methods for t in tasks], columns=[C.METHOD, C.TASK])
    x = _design(grid, methods, tasks, 1)
    return (x @ params[:x.shape[1]]).reshape(len(methods), len(tasks))


def fit_continuous(rows: pd.DataFrame, name: str, methods: list[str], tasks: list[str],
                   kind: str = CONTINUOUS, bounds: tuple[float, float] | None = None
                   ) -> tuple[MeasureModel, list[str]]:
    """Fit the mixed model to ``rows`` (``participant, method, task, value`` [, order_position]).

    Returns
    -------
    model : MeasureModel
    notes : list of str
        Fit warnings (a variance at its boundary, no convergence), said in the outputs.
    """
    from statsmodels.regression.mixed_linear_model import MixedLM

    rows = rows[rows[C.METHOD].isin(methods) & rows[C.TASK].isin(tasks)].dropna(subset=[N.VALUE])
    has_order = C.ORDER_POSITION in rows.columns and rows[C.ORDER_POSITION].notna().all()
    n_positions = int(rows[C.ORDER_POSITION].astype(float).max()) if has_order else 1
    x = _design(rows, methods, tasks, n_positions)
    y = rows[N.VALUE].to_numpy(dtype=float)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = MixedLM(y, x, groups=rows[C.PARTICIPANT].to_numpy()).fit(reml=True)
    notes = sorted({f"{name}: mixed model: {str(w.message).splitlines()[0]}" for w in caught
                    if any(word in str(w.message).lower() for word in ("converge", "boundary"))})
    params = np.asarray(result.fe_params, dtype=float)
    period = np.zeros(len(methods))
    if n_positions > 1:
        period[1:n_positions] = params[-(n_positions - 1):]
    per_cell = int(rows.groupby(CELL_KEYS).size().median())
    model = MeasureModel(name, kind, _cell_values(params, methods, tasks), period,
                         float(np.sqrt(max(float(np.asarray(result.cov_re)[0, 0]), 0.0))),
                         float(np.sqrt(result.scale)), per_cell, bounds)
    return model, notes


def fit_success(trials: pd.DataFrame, column: str, methods: list[str],
                tasks: list[str]) -> MeasureModel:
    """Per-cell logit of success with 0.5 added to successes and failures (see module notes)."""
    rows = trials[trials[C.METHOD].isin(methods) & trials[C.TASK].isin(tasks)]
    rows = rows.dropna(subset=[column])
    grouped = rows.groupby([C.METHOD, C.TASK])[column]
    wins = grouped.apply(lambda s: float((s > 0.5).sum())).unstack().reindex(
        index=methods, columns=tasks)
    count = grouped.size().unstack().reindex(index=methods, columns=tasks)
    logits = np.log((wins + 0.5) / (count - wins + 0.5)).to_numpy(dtype=float)
    per_cell = int(rows.groupby(CELL_KEYS).size().median())
    return MeasureModel("success", BINARY, logits, np.zeros(len(methods)), per_cell=per_cell)


def _trial_values(trials: pd.DataFrame, columns: tuple[str, ...]) -> pd.DataFrame | None:
    present = [c for c in columns if c in trials.columns]
    if not present:
        return None
    values = trials[present].sum(axis=1, min_count=1)
    return trials[[*CELL_KEYS, C.ORDER_POSITION]].assign(**{N.VALUE: values})


def _score_values(scores: pd.DataFrame | None, form: str, scale: str,
                  positions: pd.DataFrame) -> pd.DataFrame | None:
    if scores is None:
        return None
    rows = scores[(scores[C.FORM] == form) & (scores[C.SCALE] == scale)]
    if rows.empty:
        return None
    rows = rows[CELL_KEYS].assign(**{N.VALUE: rows[C.SCORE].to_numpy(dtype=float)})
    return rows.merge(positions, on=[C.PARTICIPANT, C.METHOD], how="left")


def _fit_into(models: dict, notes: list, rows: pd.DataFrame, name: str, methods: list[str],
              tasks: list[str], kind: str = CONTINUOUS,
              bounds: tuple[float, float] | None = None) -> None:
    """Fit one measure into ``models``; a model that cannot be fitted is skipped, said in notes."""
    try:
        models[name], fit_notes = fit_continuous(rows, name, methods, tasks, kind, bounds)
    except (np.linalg.LinAlgError, ValueError) as exc:  # e.g. a cell no participant has
        notes.append(f"{name}: the mixed model cannot be fitted ({str(exc).splitlines()[0]}); "
                     "no power computed")
        return
    notes.extend(fit_notes)


def fit_study(trials: pd.DataFrame, scores: pd.DataFrame | None, spec: AnalysisSpec,
              methods: list[str], tasks: list[str], scheme: str = "balanced-latin-square",
              scheme_seed: int = 0) -> StudyModel:
    """Fit every measure of ``spec`` found in the pilot tables (what is absent is noted, skipped).

    ``trials`` need ``order_position`` (the export writes it); scores take their participant's
    position of the method from the trials.
    """
    if C.ORDER_POSITION not in trials.columns:  # a hand-made table: no period effect is fitted
        trials = trials.assign(**{C.ORDER_POSITION: np.nan})
    positions = trials[[C.PARTICIPANT, C.METHOD, C.ORDER_POSITION]].drop_duplicates(
        [C.PARTICIPANT, C.METHOD])
    metrics, likert, notes = {}, {}, []
    for metric in spec.metrics:
        rows = (_trial_values(trials, metric.columns) if metric.source == "trials"
                else _score_values(scores, metric.form, metric.scale, positions))
        if rows is None or rows[N.VALUE].isna().all():
            notes.append(f"{metric.label}: not in the pilot data, no power computed")
            continue
        _fit_into(metrics, notes, rows, metric.name, methods, tasks)
    if spec.likert is not None:
        for item in spec.likert.items:
            rows = _score_values(scores, spec.likert.form, item, positions)
            if rows is not None:
                _fit_into(likert, notes, rows, item, methods, tasks, ORDINAL,
                          (spec.likert.min, spec.likert.max))
    success = None
    if spec.success is not None and spec.success.column in trials.columns:
        success = fit_success(trials, spec.success.column, methods, tasks)
    return StudyModel(tuple(methods), tuple(tasks), scheme, scheme_seed, metrics, likert,
                      success, tuple(notes))


@dataclass
class SimulatedStudies:
    """``S`` simulated studies of ``n`` participants, every participant with every cell.

    Attributes
    ----------
    metrics : dict
        Name -> (S, n, methods, tasks, per_cell) values.
    likert : dict
        Item -> (S, n, methods, tasks) scores.
    success : numpy.ndarray or None
        (S, n, methods, tasks, trials) of 0/1.
    positions : numpy.ndarray
        (n, methods) 0-based order position.
    """

    metrics: dict
    likert: dict
    success: np.ndarray | None
    positions: np.ndarray


def _draw(model: MeasureModel, rng: np.random.Generator, sims: int,
          positions: np.ndarray) -> np.ndarray:
    n = positions.shape[0]
    m, t = model.cells.shape
    mean = model.cells[None, None, :, :, None] + model.period[positions][None, :, :, None, None]
    if model.kind == BINARY:
        p = 1.0 / (1.0 + np.exp(-mean))
        return (rng.random((sims, n, m, t, model.per_cell)) < p).astype(float)
    person = rng.normal(0.0, model.sd_participant, (sims, n, 1, 1, 1))
    noise = rng.normal(0.0, model.sd_residual, (sims, n, m, t, model.per_cell))
    values = mean + person + noise
    if model.kind == ORDINAL:
        values = np.clip(np.rint(values), *model.bounds)
    return values


def simulate(model: StudyModel, n: int, sims: int, rng: np.random.Generator) -> SimulatedStudies:
    """Draw ``sims`` studies of ``n`` participants (participant k in counterbalancing slot k)."""
    positions = model.positions(n)
    metrics = {k: _draw(m, rng, sims, positions) for k, m in model.metrics.items()}
    likert = {k: _draw(m, rng, sims, positions)[..., 0] for k, m in model.likert.items()}
    success = None if model.success is None else _draw(model.success, rng, sims, positions)
    return SimulatedStudies(metrics, likert, success, positions)


def study_tables(sim: SimulatedStudies, index: int, model: StudyModel, spec: AnalysisSpec
                 ) -> tuple[pd.DataFrame, pd.DataFrame | None]:
    """Study ``index`` of ``sim`` as the exported trials and scores tables the pipeline reads.

    A metric summing several columns gets its simulated value in its first column, 0 in the rest.
    """
    n = sim.positions.shape[0]
    per_cell = max([v.shape[-1] for v in sim.metrics.values()]
                   + ([sim.success.shape[-1]] if sim.success is not None else [1]))
    rows, scores = [], []
    for k in range(n):
        pid = f"S{k + 1:02d}"
        for i, method in enumerate(model.methods):
            for j, task in enumerate(model.tasks):
                ids = {C.PARTICIPANT: pid, C.METHOD: method, C.TASK: task}
                for trial in range(per_cell):
                    row = {**ids, C.TRIAL: str(trial + 1),
                           C.ORDER_POSITION: float(sim.positions[k, i] + 1)}
                    for metric in spec.metrics:
                        if metric.name in sim.metrics and metric.source == "trials":
                            row.update({c: 0.0 for c in metric.columns})
                            row[metric.columns[0]] = sim.metrics[metric.name][index, k, i, j, trial]
                    if sim.success is not None:
                        row[spec.success.column] = sim.success[index, k, i, j, trial]
                    rows.append(row)
                scores += _score_rows(sim, index, k, i, j, ids, spec)
    return pd.DataFrame(rows), pd.DataFrame(scores) if scores else None


def _score_rows(sim: SimulatedStudies, index: int, k: int, i: int, j: int, ids: dict,
                spec: AnalysisSpec) -> list[dict]:
    out = []
    for metric in spec.metrics:
        if metric.name in sim.metrics and metric.source == "scores":
            out.append({**ids, C.FORM: metric.form, C.SCALE: metric.scale,
                        C.SCORE: sim.metrics[metric.name][index, k, i, j, 0]})
    for item, values in sim.likert.items():
        out.append({**ids, C.FORM: spec.likert.form, C.SCALE: item, C.SCORE: values[index, k, i, j]})
    return out
