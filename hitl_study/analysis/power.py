"""Power analysis by simulation: fit a pilot, simulate studies of each n, count significant tests.

:func:`run_power` is what ``hitl-study power`` calls. Each simulated study is analysed with the
pipeline's tests in their vectorised form (:mod:`hitl_study.analysis.power_stats`), with the
spec's alpha, correction, focal method and baselines; an effect's power at n is the share of
simulated studies in which it is significant, with a Wilson 95 % interval (docs/power.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hitl_study.analysis import names as N
from hitl_study.analysis import power_stats as fast
from hitl_study.analysis.power_model import SimulatedStudies, StudyModel, simulate
from hitl_study.analysis.spec import AnalysisSpec
from hitl_study.errors import UserInputError

#: Power an effect must reach for "the smallest n" (the usual convention, Cohen 1988).
TARGET_POWER = 0.8
#: Simulated studies drawn and analysed at once (memory stays a few MB per unit).
CHUNK = 250
KEY_FIELDS = ("measure", "test", "effect", "row", "baseline")


def _test(measure: str, test: str, effect: str, row: str, baseline: str | None,
          p: np.ndarray, significant: np.ndarray) -> dict:
    return {"measure": measure, "test": test, "effect": effect, "row": row,
            "baseline": baseline, "p": p, "significant": np.asarray(significant, dtype=bool)}


def _family(measure: str, test: str, row: str, spec: AnalysisSpec, baselines: list[str],
            ps: list[np.ndarray], better: list[np.ndarray]) -> list[dict]:
    """The focal-vs-baseline tests of one row: adjusted together, significant if also better."""
    adjusted = fast.adjust(np.stack(ps, axis=-1), spec.correction)
    out = []
    for b, baseline in enumerate(baselines):
        p_adj = adjusted[:, b]
        significant = better[b] & np.isfinite(p_adj) & (np.nan_to_num(p_adj, nan=1.0) < spec.alpha)
        out.append(_test(measure, test, f"{spec.focal} vs {baseline}", row, baseline, p_adj,
                         significant))
    return out


def _metric_tests(name: str, values: np.ndarray, model: StudyModel, spec: AnalysisSpec,
                  baselines: list[str]) -> list[dict]:
    cells = values.mean(axis=-1)  # (S, n, methods, tasks): the per-participant cell means
    out = []
    for effect, res in fast.rm_anova(cells).items():
        p = res["p_gg"]
        out.append(_test(name, "rm_anova", effect, N.OVERALL, None, p,
                         np.nan_to_num(p, nan=1.0) < spec.alpha))
    lower = spec.metric(name).better == "lower"
    focal = model.methods.index(spec.focal)
    rows = [(task, cells[..., j]) for j, task in enumerate(model.tasks)]
    rows.append((N.OVERALL, cells.mean(axis=-1)))  # each task weighs the same
    for row, by_method in rows:
        ps, better = [], []
        for baseline in baselines:
            p, diff = fast.paired_t(by_method[..., focal], by_method[..., model.methods.index(baseline)])
            ps.append(p)
            better.append(diff < 0 if lower else diff > 0)
        out += _family(name, "paired_t", row, spec, baselines, ps, better)
    return out


def _success_tests(success: np.ndarray, model: StudyModel, spec: AnalysisSpec,
                   baselines: list[str]) -> list[dict]:
    s, n, m, t, k = success.shape
    focal = model.methods.index(spec.focal)
    out = []
    for j, task in enumerate(model.tasks):
        blocks = success[:, :, :, j, :].transpose(0, 1, 3, 2).reshape(s, n * k, m)
        p = fast.cochran_q(blocks)
        out.append(_test("success", "cochran", "method", task, None, p,
                         np.nan_to_num(p, nan=1.0) < spec.alpha))
        ps, better = [], []
        for baseline in baselines:
            p, wins = fast.mcnemar_exact(blocks[..., focal], blocks[..., model.methods.index(baseline)])
            ps.append(p)
            better.append(wins)
        out += _family("success", "mcnemar_exact", task, spec, baselines, ps, better)
    return out


def _likert_tests(item: str, scores: np.ndarray, model: StudyModel, spec: AnalysisSpec,
                  baselines: list[str]) -> list[dict]:
    focal = model.methods.index(spec.focal)
    out = []
    for j, task in enumerate(model.tasks):
        ps, better = [], []
        for baseline in baselines:
            p, higher = fast.wilcoxon(scores[..., focal, j], scores[..., model.methods.index(baseline), j],
                                      spec.wilcoxon.correction)
            ps.append(p)
            better.append(higher)
        out += _family(item, "wilcoxon", task, spec, baselines, ps, better)
    return out


def study_tests(sim: SimulatedStudies, model: StudyModel, spec: AnalysisSpec) -> list[dict]:
    """Every test of the pipeline on each simulated study.

    Returns
    -------
    list of dict
        ``measure, test, effect, row, baseline, p, significant``; ``p`` and ``significant`` are
        arrays over the studies (``p`` is GG-corrected for ``rm_anova``, adjusted for the
        post-hoc families; NaN where the pipeline reports no p).
    """
    baselines = [b.method for b in spec.baselines if b.method in model.methods]
    out = []
    for name, values in sim.metrics.items():
        out += _metric_tests(name, values, model, spec, baselines)
    if sim.success is not None:
        out += _success_tests(sim.success, model, spec, baselines)
    for item, scores in sim.likert.items():
        out += _likert_tests(item, scores, model, spec, baselines)
    return out


def power_unit(model: StudyModel, spec: AnalysisSpec, n: int, sims: int, seed: int,
               chunk: int) -> dict:
    """Simulate and analyse ``sims`` studies of ``n``; one unit of :func:`run_units` work.

    Returns
    -------
    dict
        ``n, sims`` and ``counts``: ``[measure, test, effect, row, baseline, significant]`` rows.
    """
    rng = np.random.default_rng([seed, n, chunk])
    tests = study_tests(simulate(model, n, sims, rng), model, spec)
    return {"n": n, "sims": sims,
            "counts": [[*(t[k] for k in KEY_FIELDS), int(t["significant"].sum())] for t in tests]}


def wilson_interval(successes: int, trials: int, level: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a proportion (Wilson 1927), as statsmodels ``proportion_confint``."""
    from statsmodels.stats.proportion import proportion_confint

    low, high = proportion_confint(successes, trials, alpha=1 - level, method="wilson")
    # the bounds at 0 and 1 are exact; the formula leaves rounding residue (1e-19) there
    return (0.0 if successes == 0 else float(low)), (1.0 if successes == trials else float(high))


@dataclass
class PowerResult:
    """Power of every effect at every n.

    Attributes
    ----------
    rows : list of dict
        One per effect x n: ``measure, test, effect, row, baseline, n, sims, significant, power,
        ci_low, ci_high`` (names in :mod:`hitl_study.analysis.names`).
    smallest_n : list of dict
        One per effect: the key fields and ``smallest_n`` (the least n of the grid whose power
        reaches :data:`TARGET_POWER`, None if none does).
    """

    rows: list
    smallest_n: list


def collect(units: list[dict]) -> PowerResult:
    """Sum the units' counts per effect and n; power, Wilson interval and the smallest n."""
    totals: dict = {}
    for unit in units:
        for *key, count in unit["counts"]:
            entry = totals.setdefault((tuple(key), unit["n"]), [0, 0])
            entry[0] += count
            entry[1] += unit["sims"]
    rows = []
    first_seen = {key: i for i, (key, _) in reversed(list(enumerate(totals)))}
    # effects in the order the analysis runs them (measure by measure), each over its n
    for (key, n), (hits, sims) in sorted(totals.items(),
                                         key=lambda item: (first_seen[item[0][0]], item[0][1])):
        low, high = wilson_interval(hits, sims)
        rows.append({**dict(zip(KEY_FIELDS, key)), N.N: n, N.SIMS: sims, N.SIGNIFICANT: hits,
                     N.POWER: hits / sims, N.CI_LOW: low, N.CI_HIGH: high})
    smallest = {}
    for row in sorted(rows, key=lambda r: r[N.N]):
        key = tuple(row[k] for k in KEY_FIELDS)
        smallest.setdefault(key, None)
        if smallest[key] is None and row[N.POWER] >= TARGET_POWER:
            smallest[key] = row[N.N]
    return PowerResult(rows, [{**dict(zip(KEY_FIELDS, k)), N.SMALLEST_N: v}
                              for k, v in smallest.items()])


def check_grid(ns: list[int], sims: int, effect_scale: float) -> None:
    """Refuse n < 2, sims < 1 or a negative / non-finite effect scale, in one line."""
    if not ns:
        raise UserInputError("--n: give at least one number of participants")
    bad = [n for n in ns if n < 2]
    if bad:
        raise UserInputError(f"--n {bad[0]}: expected at least 2 participants per study")
    if sims < 1:
        raise UserInputError(f"--sims {sims}: expected at least 1 simulation")
    if not np.isfinite(effect_scale) or effect_scale < 0:
        raise UserInputError(f"--effect-scale {effect_scale}: expected a finite number >= 0")


def power_units(model: StudyModel, spec: AnalysisSpec, ns: list[int], sims: int,
                seed: int) -> list[dict]:
    """The units of work: each n in chunks of at most :data:`CHUNK` simulated studies."""
    units = []
    for n in ns:
        for chunk, start in enumerate(range(0, sims, CHUNK)):
            units.append({"model": model, "spec": spec, "n": n, "sims": min(CHUNK, sims - start),
                          "seed": seed, "chunk": chunk})
    return units
