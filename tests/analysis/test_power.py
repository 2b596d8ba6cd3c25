"""Power analysis by simulation: the fast tests equal the pipeline's, and the simulated power
matches closed-form power where one exists."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pingouin as pg
import pytest
from scipy import stats

from hitl_study.analysis import power_stats
from hitl_study.analysis.example import make_example_study
from hitl_study.analysis.io import StudyTables
from hitl_study.analysis.pipeline import run_statistics
from hitl_study.analysis.power import study_tests
from hitl_study.analysis.power_model import (CONTINUOUS, MeasureModel, StudyModel, fit_study,
                                             simulate, study_tables)
from hitl_study.analysis.spec import AnalysisSpec, Baseline, Level, MetricSpec
from tests.analysis.conftest import run_cli

METHODS = ["cartesian", "point_and_go", "hitl_d"]
TASKS = ["unstack", "screwdriver", "shape_match"]


def _pipeline_values(results: dict) -> dict:
    """(measure, test, effect, row, baseline) -> (p, significant) as results.json holds them."""
    out = {}
    for metric, anova in results["anova"].items():
        for e in anova["effects"]:
            out[(metric, "rm_anova", e["effect"], "Overall", None)] = (e["p_gg"], None)
    pairs = [(m, "paired_t", e) for m, es in results["posthoc"].items() for e in es]
    pairs += [("success", "mcnemar_exact", e) for e in results["mcnemar"]]
    pairs += [(e["item"], "wilcoxon", e) for e in results["wilcoxon"]]
    for measure, test, e in pairs:
        key = (measure, test, f"{e['focal']} vs {e['baseline']}", e["row"], e["baseline"])
        out[key] = (e["p_adj"], e["significant"])
    for e in results["cochran"]:
        out[("success", "cochran", "method", e["row"], None)] = (e["p"], None)
    return out


@pytest.mark.parametrize("n", [5, 9])
def test_fast_tests_equal_the_pipeline_on_simulated_studies(n):
    example = make_example_study(12, seed=0)
    spec = AnalysisSpec()
    model = fit_study(example["trials"], example["scores"], spec, METHODS, TASKS)
    sim = simulate(model, n, 3, np.random.default_rng(11))
    fast = study_tests(sim, model, spec)
    assert len(fast) == 95  # 4 metrics x 11, success 3 + 6, 7 items x 3 tasks x 2
    for i in range(3):
        trials, scores = study_tables(sim, i, model, spec)
        expected = _pipeline_values(run_statistics(StudyTables(trials, scores), spec).results)
        assert len(expected) == len(fast)
        for test in fast:
            key = tuple(test[k] for k in ("measure", "test", "effect", "row", "baseline"))
            p, significant = expected[key]
            if p is None:
                assert not np.isfinite(test["p"][i]), key
            else:
                assert test["p"][i] == pytest.approx(p, rel=1e-9, abs=1e-15), key
            if significant is not None:
                assert bool(test["significant"][i]) == significant, key


def test_fast_tests_equal_the_pipeline_with_one_task():
    # one task: the pipeline's one-way ANOVA (method only) and the task row plus Overall
    model = _one_way([0.0, 0.3, 0.5], 0.6, 1.0)
    spec = _spec(model)
    sim = simulate(model, 6, 4, np.random.default_rng(12))
    fast = study_tests(sim, model, spec)
    assert [t["effect"] for t in fast] == ["method", "m2 vs m0", "m2 vs m0"]
    for i in range(4):
        trials, _ = study_tables(sim, i, model, spec)
        expected = _pipeline_values(run_statistics(StudyTables(trials), spec).results)
        for test in fast:
            key = tuple(test[k] for k in ("measure", "test", "effect", "row", "baseline"))
            assert test["p"][i] == pytest.approx(expected[key][0], rel=1e-9), key


def _one_way(means: list[float], sd_participant: float, sd_residual: float) -> StudyModel:
    cells = np.array(means, dtype=float)[:, None]
    metric = MeasureModel("time", CONTINUOUS, cells, np.zeros(len(means)), sd_participant,
                          sd_residual, per_cell=1)
    return StudyModel(tuple(f"m{i}" for i in range(len(means))), ("task",), metrics={"time": metric})


def _mc_se(power: float, sims: int) -> float:
    return float(np.sqrt(max(power * (1 - power), 1e-4) / sims))


@pytest.mark.parametrize("n", [8, 12, 20])
def test_rm_anova_power_matches_pingouin_power_rm_anova(n):
    # one factor, 3 levels, compound symmetry: corr = 0.5, Cohen's f = sd(means) / total sd
    # (G*Power's definition, which pingouin.power_rm_anova follows, Faul et al. 2007)
    means, sd_p, sd_e = [0.0, 0.25, 0.5], 1.0 / np.sqrt(2), 1.0 / np.sqrt(2)
    f_squared = np.var(means) / (sd_p ** 2 + sd_e ** 2)
    eta_squared = f_squared / (1 + f_squared)
    expected = pg.power_rm_anova(eta_squared=eta_squared, m=3, n=n, corr=0.5)
    sims = 4000
    sim = simulate(_one_way(means, sd_p, sd_e), n, sims, np.random.default_rng([1, n]))
    res = power_stats.rm_anova(sim.metrics["time"].mean(axis=-1))["method"]
    simulated = float(np.mean(res["p"] < 0.05))
    assert abs(simulated - expected) < 3 * _mc_se(expected, sims), (simulated, expected)
    # the GG-corrected test the pipeline reports can only be more conservative
    assert np.mean(res["p_gg"] < 0.05) <= simulated


@pytest.mark.parametrize("n", [8, 12, 20])
def test_two_level_anova_through_the_pipeline_path_matches_pingouin(n):
    # two levels: epsilon is 1, so the pipeline's GG p is the plain one
    means, sd_p, sd_e = [0.0, 0.6], 0.5, 1.0
    f_squared = np.var(means) / (sd_p ** 2 + sd_e ** 2)
    corr = sd_p ** 2 / (sd_p ** 2 + sd_e ** 2)
    expected = pg.power_rm_anova(eta_squared=f_squared / (1 + f_squared), m=2, n=n, corr=corr)
    sims = 4000
    model = _one_way(means, sd_p, sd_e)
    spec = _spec(model)
    tests = study_tests(simulate(model, n, sims, np.random.default_rng([2, n])), model, spec)
    anova = next(t for t in tests if t["test"] == "rm_anova")
    simulated = float(anova["significant"].mean())
    assert abs(simulated - expected) < 3 * _mc_se(expected, sims), (simulated, expected)


def _spec(model: StudyModel) -> AnalysisSpec:
    methods = model.methods
    return AnalysisSpec(
        focal=methods[-1], methods=tuple(Level(id=m, label=m) for m in methods),
        tasks=(Level(id="task", label="Task"),), baselines=(Baseline(method=methods[0],
                                                                     mark="bold"),),
        metrics=(MetricSpec(name="time", label="Time", source="trials", columns=("t",)),),
        success=None, likert=None, figures={"boxplots": (), "bars": None})


@pytest.mark.parametrize("n", [8, 12, 20])
def test_paired_t_power_matches_the_noncentral_t(n):
    # focal 0.5 lower (better) than the baseline; the differences have sd sqrt(2) x sd_e, so
    # dz = 0.5 / sqrt(2) / 0.8. Exact power of "significant and better", the noncentral-t formula
    # of R's power.t.test(type = "paired", strict = FALSE): P(T' > t_crit), T' ~ t(n-1, dz sqrt n)
    model = _one_way([0.5, 0.0], 2.0, 0.8)
    dz = 0.5 / (np.sqrt(2) * 0.8)
    critical = stats.t.ppf(0.975, n - 1)
    expected = float(stats.nct.sf(critical, n - 1, dz * np.sqrt(n)))
    sims = 4000
    tests = study_tests(simulate(model, n, sims, np.random.default_rng([3, n])), model,
                        _spec(model))
    posthoc = next(t for t in tests if t["test"] == "paired_t" and t["row"] == "task")
    simulated = float(posthoc["significant"].mean())
    assert abs(simulated - expected) < 3 * _mc_se(expected, sims), (simulated, expected)


def test_no_effect_gives_the_type_one_error_rate():
    model = _one_way([0.0, 0.4, 0.8], 1.0, 1.0).scaled(0.0)
    assert np.allclose(model.metrics["time"].cells, 0.0)
    sims = 4000
    res = power_stats.rm_anova(simulate(model, 10, sims, np.random.default_rng(4))
                               .metrics["time"].mean(axis=-1))["method"]
    rate = float(np.mean(res["p"] < 0.05))
    assert abs(rate - 0.05) < 3 * _mc_se(0.05, sims)


def test_effect_scale_keeps_the_reference_cell():
    model = _one_way([10.0, 12.0, 16.0], 1.0, 1.0).scaled(0.5)
    assert model.metrics["time"].cells[:, 0].tolist() == [10.0, 11.0, 13.0]


def test_holm_matches_the_pipeline_adjust():
    from hitl_study.analysis.anova import adjust

    p = np.array([[0.01, 0.04, 0.03], [0.2, np.nan, 0.01], [0.5, 0.5, 0.001]])
    for method in ("holm", "bonferroni", "none"):
        fast = power_stats.adjust(p, method)
        for row, expected in zip(fast, p):
            want = [np.nan if v is None else v for v in adjust(
                [None if np.isnan(x) else float(x) for x in expected], method)]
            assert np.allclose(row, want, equal_nan=True), method


def test_power_cli_outputs(example_export, tmp_path):
    out = tmp_path / "power"
    assert run_cli("power", "--pilot", example_export, "--include-synthetic", "--n", "6", "12",
                   "--sims", "300", "--seed", "3", "--out", out) == 0
    document = json.loads((out / "power.json").read_text(encoding="utf-8"))
    assert document["label"] is None and document["grid"]["ns"] == [6, 12]
    rows = document["power"]
    assert len(rows) == 95 * 2 and all(r["sims"] == 300 for r in rows)
    method = [r for r in rows if r["measure"] == "completion_time" and r["effect"] == "method"]
    assert [r["n"] for r in method] == [6, 12]
    for r in rows:
        assert r["ci_low"] <= r["power"] <= r["ci_high"]
    mode = next(r for r in document["smallest_n"] if r["measure"] == "mode_switches"
                and r["effect"] == "method")
    assert mode["smallest_n"] == 6  # HITL-D has one mode: ~0.3 vs 6-9 switches
    for name in ("power.csv", "power.html", "figures/power_curve.png",
                 "figures/power_curve.svg", "figures/power_curve.csv"):
        assert (out / name).is_file(), name
    # the same seed gives the same numbers, in worker processes too
    again = tmp_path / "again"
    assert run_cli("power", "--pilot", example_export, "--include-synthetic", "--n", "6,12",
                   "--sims", "300", "--seed", "3", "--jobs", "2", "--out", again) == 0
    assert json.loads((again / "power.json").read_text(encoding="utf-8"))["power"] == rows


@pytest.mark.parametrize("args, message", [
    (["--n", "1"], "--n 1: expected at least 2 participants per study"),
    (["--n", "6", "x"], "--n 'x': expected whole numbers of participants"),
    (["--sims", "0"], "--sims 0: expected at least 1 simulation"),
    (["--effect-scale", "-1"], "--effect-scale -1.0: expected a finite number >= 0"),
])
def test_power_bad_grid_is_one_line(example_export, tmp_path, capsys, args, message):
    assert run_cli("power", "--pilot", example_export, "--include-synthetic", "--out",
                   tmp_path / "o", *args) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"error: {message}"
    assert not (tmp_path / "o").exists()


def test_power_missing_pilot_and_mismatches(example_export, tmp_path, capsys):
    assert run_cli("power", "--trials", tmp_path / "nope.csv", "--out", tmp_path / "o") == 2
    assert capsys.readouterr().err.strip() == f"error: {tmp_path / 'nope.csv'}: no such file"
    spec = tmp_path / "spec.yaml"
    spec.write_text("focal: teleporter\n", encoding="utf-8")
    assert run_cli("power", "--pilot", example_export, "--include-synthetic", "--spec", spec,
                   "--out", tmp_path / "o") == 2
    assert "focal: method(s) teleporter not in the trials" in capsys.readouterr().err
    protocol = tmp_path / "protocol.yaml"
    protocol.write_text("study: s\nmethods: [{controller: cartesian}, {controller: hitl_d}]\n"
                        "tasks: [{task: unstack}]\n", encoding="utf-8")
    assert run_cli("power", "--pilot", example_export, "--include-synthetic", "--protocol",
                   protocol, "--out", tmp_path / "o") == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert err.startswith(f"error: {protocol}: the pilot has point_and_go, screwdriver, "
                          "shape_match, which the protocol does not list")


def test_a_pilot_of_one_participant_is_refused(example_export, tmp_path, capsys):
    import pandas as pd

    trials = pd.read_csv(example_export / "trials.csv")
    trials[trials["participant"] == "P01"].to_csv(tmp_path / "trials.csv", index=False)
    assert run_cli("power", "--trials", tmp_path / "trials.csv", "--include-synthetic",
                   "--out", tmp_path / "o") == 2
    assert capsys.readouterr().err.strip() == (
        f"error: {tmp_path / 'trials.csv'}: the pilot has 1 participant(s); the model needs at "
        "least 2")


def test_power_applies_the_spec_exclusions(example_export, tmp_path):
    spec = tmp_path / "spec.yaml"
    spec.write_text("exclude:\n  - {participant: P02, reason: pilot run of the experimenter}\n",
                    encoding="utf-8")
    out = tmp_path / "power"
    assert run_cli("power", "--pilot", example_export, "--include-synthetic", "--spec", spec,
                   "--n", "6", "--sims", "20", "--out", out) == 0
    document = json.loads((out / "power.json").read_text(encoding="utf-8"))
    assert document["design"]["n_pilot"] == 11
    assert document["excluded"][0]["participant"] == "P02"
    assert "P02: pilot run of the experimenter" in (out / "power.html").read_text(encoding="utf-8")


SHIPPED_SPEC = Path(__file__).resolve().parents[2] / "analysis" / "user_study.yaml"


@pytest.mark.parametrize("old, new, key", [
    ("    test: rm_anova", "    test: friedman", "metrics.0.test"),
    ("completion_time: all", "completion_time: successful", "completion_time"),
])
def test_power_refuses_tests_it_does_not_simulate(example_export, tmp_path, capsys, old, new,
                                                  key):
    # the fast statistics are the RM ANOVA family on every trial: another test is refused, in
    # one line naming the spec key, not simulated as an RM ANOVA
    spec = tmp_path / "spec.yaml"
    spec.write_text(SHIPPED_SPEC.read_text(encoding="utf-8").replace(old, new, 1),
                    encoding="utf-8")
    assert run_cli("power", "--pilot", example_export, "--include-synthetic", "--spec", spec,
                   "--out", tmp_path / "o") == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{key}:" in err and "power simulates" in err
    assert not (tmp_path / "o").exists()
