"""``hitl-study power`` end to end: load and check the pilot, fit, simulate on a backend, write.

:func:`run_power` checks every input (grid, spec, protocol, pilot tables, OUT) before any
simulation starts; :func:`simulate_pilot` first runs simulated participants and exports them,
for a model-based estimate (docs/power.md).
"""

from __future__ import annotations

import time
from pathlib import Path

from hitl_study.analysis import names as N
from hitl_study.analysis.exclusions import apply_exclusions, check_exclusions
from hitl_study.analysis.io import StudyTables, leave_out_synthetic, load_tables
from hitl_study.analysis.pipeline import check_against_spec, resolve_spec, study_levels
from hitl_study.analysis.power import (CHUNK, TARGET_POWER, check_grid, collect, power_unit,
                                       power_units)
from hitl_study.analysis.power_model import StudyModel, fit_study
from hitl_study.analysis.provenance import package_versions
from hitl_study.analysis.spec import AnalysisSpec
from hitl_study.atomic import check_replaceable
from hitl_study.errors import UserInputError

DEFAULT_NS = (6, 8, 10, 12, 16, 20, 24)


def _check_fast_path(spec: AnalysisSpec, tables: StudyTables, spec_path) -> None:
    """Refuse what the fast statistics do not simulate, naming the spec key.

    They are the RM ANOVA family on every trial (``test: rm_anova``, ``completion_time: all``) and
    scipy's asymptotic Wilcoxon with zeros dropped.
    """
    other = [k for k, m in enumerate(spec.metrics) if m.test != "rm_anova"]
    if other:
        k = other[0]
        raise UserInputError(f"power simulates the RM ANOVA family only, metric "
                             f"{spec.metrics[k].name!r} asks for {spec.metrics[k].test}",
                             path=spec_path, key=f"metrics.{k}.test")
    if spec.completion_time != "all":
        raise UserInputError("power simulates every trial's time, the spec asks for "
                             f"completion_time: {spec.completion_time}", path=spec_path,
                             key="completion_time")
    w = spec.wilcoxon
    if spec.likert is None or tables.scores is None:
        return
    if w.method != "asymptotic" or w.zero_method != "wilcox":
        raise UserInputError(
            f"power simulates the Wilcoxon test with method asymptotic and zero_method wilcox "
            f"only, the spec asks for {w.method}/{w.zero_method}", path=spec_path, key="wilcoxon")


def _design(tables: StudyTables, spec: AnalysisSpec, protocol) -> tuple[list, list, str, int]:
    """Methods, tasks, counterbalancing scheme and seed; the protocol's when one is given."""
    methods, tasks = study_levels(tables, spec)
    if protocol is None:
        return methods, tasks, "balanced-latin-square", 0
    from hitl_study.study.protocol import load_protocol

    loaded = load_protocol(protocol, check_names=False).protocol
    ids = [m.id for m in loaded.methods]
    task_ids = [t.id for t in loaded.tasks]
    stray = [m for m in methods if m not in ids] + [t for t in tasks if t not in task_ids]
    if stray:
        raise UserInputError(f"the pilot has {', '.join(stray)}, which the protocol does not "
                             f"list (methods {', '.join(ids)}; tasks {', '.join(task_ids)})",
                             path=protocol)
    # the Latin square is over the protocol's methods in its order, as sessions draw them
    return ([m for m in ids if m in methods], [t for t in task_ids if t in tasks],
            loaded.counterbalancing.scheme, loaded.counterbalancing.seed)


def _model_summary(model: StudyModel) -> dict:
    measures = {**model.metrics, **model.likert}
    if model.success is not None:
        measures["success"] = model.success
    return {name: {"kind": m.kind, "cells": m.cells.round(6).tolist(),
                   "period": m.period.round(6).tolist(), "sd_participant": round(m.sd_participant, 6),
                   "sd_residual": round(m.sd_residual, 6), "per_cell": m.per_cell}
            for name, m in measures.items()}


def _document(spec: AnalysisSpec, tables: StudyTables, model: StudyModel, excluded: list,
              ns: list[int], sims: int, effect_scale: float, seed: int, backend: str, spec_path,
              protocol, label: str | None, design: tuple) -> dict:
    """power.json without the results: what was asked, the design, the fitted model."""
    methods, tasks, scheme, scheme_seed = design
    n_pilot = int(tables.trials["participant"].nunique())
    return {
        "title": f"{spec.title}: power by simulation", "label": label,
        "summary": (f"Pilot of {n_pilot} participants; {sims} simulated studies per n for n = "
                    f"{', '.join(map(str, ns))}; effect scale {effect_scale:g}; alpha "
                    f"{spec.alpha:g}, {spec.correction} correction; focal method {spec.focal}; "
                    f"target power {TARGET_POWER}."),
        "notes": [*tables.notes, *model.notes],
        "grid": {"ns": ns, "sims": sims, "effect_scale": effect_scale, "seed": seed,
                 "backend": backend, "chunk": CHUNK},
        "design": {"methods": methods, "tasks": tasks, "focal": spec.focal,
                   "baselines": [b.method for b in spec.baselines],
                   "counterbalancing": scheme, "counterbalancing_seed": scheme_seed,
                   "alpha": spec.alpha, "correction": spec.correction, "n_pilot": n_pilot,
                   "spec": None if spec_path is None else str(spec_path),
                   "protocol": None if protocol is None else str(protocol)},
        "model": _model_summary(model), N.EXCLUDED: excluded, "sources": tables.sources,
        "versions": package_versions(),
    }


def load_pilot(spec: AnalysisSpec, spec_path, pilot=None, trials=None, scores=None,
               include_synthetic: bool = False) -> tuple[StudyTables, list[dict]]:
    """The pilot's tables, checked as ``analyze`` checks them, exclusions applied."""
    tables = load_tables(data=pilot, trials=trials, scores=scores, include_synthetic=True)
    check_against_spec(tables, spec)
    check_exclusions(tables, spec, spec_path)
    if not include_synthetic:
        tables = leave_out_synthetic(tables)
    tables, excluded = apply_exclusions(tables, spec)
    people = tables.trials["participant"].nunique()
    if people < 2:  # the participant variance needs two at least
        raise UserInputError(f"the pilot has {people} participant(s); the model needs at least 2",
                             path=tables.origin("trials").path)
    return tables, excluded


def check_power_run(out: str | Path, spec: str | Path | None = None, ns=DEFAULT_NS,
                    sims: int = 1000, effect_scale: float = 1.0, backend: str = "local",
                    address: str | None = None, protocol=None) -> tuple[list[int], AnalysisSpec]:
    """Refuse (``UserInputError``) what :func:`run_power` cannot use, before any work is done.

    ``power --simulate`` calls it before simulating the pilot, so that a bad ``--out`` or spec
    is refused before minutes of simulation and before anything is written to ``--data``.

    Returns
    -------
    tuple
        The sorted distinct study sizes and the analysis spec.
    """
    from hitl_study.workflows.backends import check_backend

    ns = sorted(set(int(n) for n in ns))
    check_grid(ns, sims, effect_scale)
    check_backend(backend, address)
    analysis_spec = resolve_spec(spec, protocol)
    check_replaceable(out, legacy_markers=(N.POWER_JSON,))
    return ns, analysis_spec


def run_power(out: str | Path, spec: str | Path | None = None, pilot=None, trials=None,
              scores=None, ns=DEFAULT_NS, sims: int = 1000, effect_scale: float = 1.0,
              backend: str = "local", jobs: int = 1, address: str | None = None, seed: int = 0,
              protocol=None, include_synthetic: bool = False, label: str | None = None,
              progress: bool = True) -> dict:
    """Power of every test of ``spec`` at each n, from a pilot; outputs into ``out``.

    Parameters
    ----------
    out : str or Path
        Output directory, replaced as a whole (new, empty or an earlier power output).
    spec : str or Path, optional
        Analysis spec (default: the HITL-D study's).
    pilot, trials, scores
        The pilot: an export directory, or trials (and scores) files, as ``analyze`` reads them.
    ns : sequence of int
        Study sizes (each >= 2).
    sims : int
        Simulated studies per n.
    effect_scale : float
        Multiplies the fitted method/task effects (1: the pilot's; 0: no effect, power = alpha).
    backend, jobs, address
        Where the simulations run (:func:`hitl_study.workflows.backends.run_units`).
    seed : int
        Study k of chunk c at n draws from ``numpy.random.default_rng([seed, n, c])``: the same
        numbers on every backend.
    protocol : str or Path, optional
        Its methods, tasks, focal method and counterbalancing, as ``analyze --protocol`` takes
        them (default: balanced Latin square over the data's methods in spec order).
    label : str, optional
        A banner for every output (``--simulate``: "model-based estimate ...").

    Returns
    -------
    dict
        The power.json document: ``title, label, summary, notes, grid {ns, sims, effect_scale,
        seed, backend, chunk}, design, model, excluded, sources, versions, seconds, power`` (rows
        of ``measure, test, effect, row, baseline, n, sims, significant, power, ci_low, ci_high``)
        and ``smallest_n``.
    """
    from hitl_study.analysis.power_report import write_power_outputs
    from hitl_study.workflows.backends import run_units

    ns, analysis_spec = check_power_run(out, spec, ns, sims, effect_scale, backend, address,
                                        protocol)
    tables, excluded = load_pilot(analysis_spec, spec, pilot, trials, scores, include_synthetic)
    _check_fast_path(analysis_spec, tables, spec)
    methods, tasks, scheme, scheme_seed = _design(tables, analysis_spec, protocol)
    started = time.perf_counter()
    model = fit_study(tables.trials, tables.scores, analysis_spec, methods, tasks, scheme,
                      scheme_seed)
    units = run_units(power_unit, power_units(model.scaled(effect_scale), analysis_spec, ns, sims,
                                              seed), backend=backend, jobs=jobs, address=address,
                      description=f"power: {sims} studies x {len(ns)} n", show_progress=progress)
    result = collect(units)
    document = _document(analysis_spec, tables, model, excluded, ns, sims, effect_scale, seed,
                         backend, spec, protocol, label, (methods, tasks, scheme, scheme_seed))
    document["seconds"] = round(time.perf_counter() - started, 3)
    write_power_outputs(result, document, Path(out))
    return {**document, N.POWER: result.rows, N.SMALLEST_N: result.smallest_n}


def simulate_pilot(protocol: str | Path, participants: int, data: str | Path, seed: int = 0,
                   jobs: int = 1, backend: str = "local", address: str | None = None) -> Path:
    """Run ``participants`` simulated participants of ``protocol`` into ``data`` and export them.

    Returns
    -------
    Path
        The export directory (``data/export``), the pilot of a model-based estimate.
    """
    from hitl_study.study.export import export_study
    from hitl_study.study.preflight import validate_protocol
    from hitl_study.workflows.checkpoints import PolicyCheckpoints
    from hitl_study.workflows.simulation import simulate_study

    validate_protocol(protocol, checkpoints=PolicyCheckpoints())
    simulate_study(protocol, data, participants, seed=seed, jobs=jobs, backend=backend,
                   address=address)
    export = Path(data) / "export"
    export_study(data, export)
    return export
