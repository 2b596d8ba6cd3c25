"""The report's statistics against reference values, and the orientation diagnostics' rules."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from hitl_study import constants as C
from hitl_study import quaternions as Q
from hitl_study.experiments.diagnostics import PHASE_ETA_SQUARED, phase_structure
from hitl_study.experiments.evaluation import plan_error_deg
from hitl_study.experiments.report import paired_method_tests, success_table
from hitl_study.types import Phase


def _trials(successes: dict[str, list[bool]], region: str = "id") -> pd.DataFrame:
    """Trial rows of one task, n = 3, one region: per method its successes by layout 0, 1, ..."""
    rows = [{C.TRIAL_ID: f"{m}:{i}", C.TRAIN_TASK: "pour", C.METHOD: m, C.N_DEMOS: 3,
             C.REGION: region, C.LAYOUT_SEED: i, C.SUCCESS: s}
            for m, values in successes.items() for i, s in enumerate(values)]
    return pd.DataFrame(rows)


def test_the_success_rate_has_the_wilson_interval_of_r():
    # R: binom::binom.confint(7, 10, methods = "wilson") -> 0.3967781, 0.8922087
    # (prop.test(7, 10, correct = FALSE)$conf.int gives the same bounds)
    table = success_table(_trials({"hitl_d": [True] * 7 + [False] * 3}))
    row = table.iloc[0]
    assert (row[C.TRIALS], row[C.SUCCESSES], row[C.SUCCESS_RATE]) == (10, 7, 0.7)
    assert row[C.CI_LOW] == pytest.approx(0.3967781, abs=1e-6)
    assert row[C.CI_HIGH] == pytest.approx(0.8922087, abs=1e-6)
    # 0 of 3: exact 0 below, R's binom.confint(0, 3, methods = "wilson") upper 0.5614970
    none = success_table(_trials({"hitl_d": [False] * 3})).iloc[0]
    assert none[C.CI_LOW] == 0.0 and none[C.CI_HIGH] == pytest.approx(0.5614970, abs=1e-6)


def test_mcnemar_is_exact_on_the_layouts_paired_and_fisher_matches_r():
    # layouts 0-1 both succeed, 2 only HITL-D, 3-7 only HITL-HGD, 8-9 neither:
    # discordant 1 vs 5, R: binom.test(1, 6)$p.value = 0.21875
    d = [True, True, True, False, False, False, False, False, False, False]
    hgd = [True, True, False, True, True, True, True, True, False, False]
    table = paired_method_tests(_trials({"hitl_d": d, "hitl_hgd": hgd}), ["hitl_d", "hitl_hgd"])
    row = table.iloc[0]
    assert (row["method_a"], row["method_b"], row["pairs"]) == ("hitl_d", "hitl_hgd", 10)
    assert (row["both"], row["only_a"], row["only_b"], row["neither"]) == (2, 1, 5, 2)
    assert row["mcnemar_p"] == pytest.approx(0.21875, abs=1e-12)
    # 3/10 vs 7/10, R: fisher.test(matrix(c(3, 7, 7, 3), 2))$p.value = 0.1788954
    assert row["fisher_p"] == pytest.approx(0.1788954, abs=1e-6)
    assert row["fisher_odds_ratio"] == pytest.approx(3 * 3 / (7 * 7))


def test_the_pairs_are_by_layout_not_by_row_order():
    d = _trials({"hitl_d": [True, False, False]})
    hgd = _trials({"hitl_hgd": [False, False, True]}).iloc[::-1]  # stored in another order
    row = paired_method_tests(pd.concat([d, hgd]), ["hitl_d", "hitl_hgd"]).iloc[0]
    assert (row["both"], row["only_a"], row["only_b"], row["neither"]) == (0, 1, 1, 1)
    assert row["mcnemar_p"] == 1.0


def test_phase_structure_is_eta_squared_of_the_errors_by_phase():
    # errors 1, 2, 3 in phase 0 and 4, 5, 6 in phase 1: one-way ANOVA, pingouin.anova's np2 =
    # SS_between / SS_total = 13.5 / 17.5 = 0.771429
    trials = pd.DataFrame([{C.TRIAL_ID: "t", C.TRAIN_TASK: "pour", C.METHOD: "hitl_d",
                            C.N_DEMOS: 1}])
    queries = pd.DataFrame([{C.TRIAL_ID: "t", C.QUERY: i, C.T_S: i, C.PROGRESS: i / 6,
                             C.PHASE: f"p{i // 3}", C.PHASE_INDEX: i // 3, C.ERROR_DEG: e}
                            for i, e in enumerate([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])])
    row = phase_structure(trials, queries).iloc[0]
    assert row[PHASE_ETA_SQUARED] == pytest.approx(13.5 / 17.5)
    assert row[C.QUERIES] == 6 and row["phases"] == 2


def _down(yaw_deg: float) -> np.ndarray:
    """The tool pointing down, turned ``yaw_deg`` about the vertical (a matrix)."""
    from hitl_study.sim.tasks.base import down_quaternion

    return Q.matrix(down_quaternion(math.radians(yaw_deg)))


def test_the_plan_error_takes_the_nearest_of_symmetric_targets():
    from hitl_study.sim.tasks.base import down_quaternion

    phase = Phase("grasp", "cube", np.zeros(3), down_quaternion(0.0),
                  yaw_period=math.pi / 2)
    assert plan_error_deg(_down(30.0), phase) == pytest.approx(30.0, abs=1e-6)
    assert plan_error_deg(_down(80.0), phase) == pytest.approx(10.0, abs=1e-6)  # 90 is as good
    only_one = Phase("grasp", "cube", np.zeros(3), down_quaternion(0.0))
    assert plan_error_deg(_down(80.0), only_one) == pytest.approx(80.0, abs=1e-6)
    anything = Phase("transport", "cube", np.zeros(3), None)
    assert math.isnan(plan_error_deg(_down(80.0), anything))
