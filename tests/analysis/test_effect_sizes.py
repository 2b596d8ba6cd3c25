"""Confidence intervals of effect sizes against published values.

Partial eta squared: apaTables ``get.ci.partial.eta.squared`` (R; MBESS ``conf.limits.ncf``),
whose documented output and tests reproduce Smithson (2001, p. 619; Educational and Psychological
Measurement 61(4), 605-632) and Fidler & Thompson (2001, Tables 6 and 8; EPM 61(4), 575-604).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from hitl_study.analysis.effect_sizes import hedges_g_ci, np2_ci, rank_biserial_ci


@pytest.mark.parametrize("f_value, df1, df2, low, high", [
    (6.00, 1, 42, 0.01170243, 0.2801166),   # Smithson (2001) main effect a
    (2.65, 6, 42, 0.01744483, 0.3577174),   # Smithson (2001) main effect b
    (2.60, 6, 42, 0.01473858, 0.3537137),   # apaTables example
    (2.50, 6, 42, 0.009, 0.3455),           # Smithson (2001) interaction (apaTables test, 3-4 dp)
    (1.50, 1, 16, 0.0, 0.3166901),          # Fidler & Thompson (2001), lower limit clipped at 0
    (4.00, 3, 16, 0.03574041, 0.5670909),   # Fidler & Thompson (2001)
    (1.50, 3, 16, 0.0, 0.3777952),          # Fidler & Thompson (2001)
])
def test_np2_ci_published(f_value, df1, df2, low, high):
    got_low, got_high = np2_ci(f_value, df1, df2, 0.90)
    assert got_low == pytest.approx(low, abs=5e-4)
    assert got_high == pytest.approx(high, abs=5e-4)


def test_np2_ci_brackets_the_estimate_and_widens_with_level():
    f_value, df1, df2 = 12.632, 2, 18  # pingouin rm_anova2 interaction, np2 = .584
    np2 = f_value * df1 / (f_value * df1 + df2)
    low90, high90 = np2_ci(f_value, df1, df2, 0.90)
    low95, high95 = np2_ci(f_value, df1, df2, 0.95)
    assert low95 < low90 < np2 < high90 < high95
    assert np2_ci(None, 2, 18) == (None, None) and np2_ci(5.0, 2, 18, level=0.0) == (None, None)


def test_hedges_g_ci_is_pingouins_normal_approximation():
    focal = np.array([61.0, 55.2, 70.3, 48.9, 66.0, 59.4, 52.8, 63.1])
    baseline = np.array([75.5, 62.0, 81.2, 60.3, 70.1, 73.8, 58.7, 79.9])
    g, low, high = hedges_g_ci(focal, baseline, 0.95)
    n = focal.size
    d_av = (focal.mean() - baseline.mean()) / math.sqrt((focal.var(ddof=1) + baseline.var(ddof=1)) / 2)
    expected_g = d_av * (1 - 3 / (4 * (2 * n) - 9))  # Hedges' J with nx + ny = 2n (pingouin)
    se = math.sqrt(1 / n + expected_g ** 2 / (2 * n))
    crit = stats.t.ppf(0.975, n - 1)
    assert g == pytest.approx(expected_g, rel=1e-9)
    assert (low, high) == pytest.approx((expected_g - crit * se, expected_g + crit * se), rel=1e-9)
    assert low < g < high < 0  # every focal value is lower: the interval excludes 0
    assert hedges_g_ci(focal[:1], baseline[:1]) == (None, None, None)


def test_rank_biserial_ci_fisher_z():
    # n = 10 non-zero differences, r = .6: atanh(.6) = 0.693147, SE = sqrt(2 * 21 / (3 * 10 * 11))
    # = 0.356753, 1.959964 * SE = 0.699223 -> tanh(-0.006076) = -0.00608, tanh(1.392370) = 0.88369
    low, high = rank_biserial_ci(0.6, 10, 0.95)
    assert (low, high) == pytest.approx((-0.00608, 0.88369), abs=1e-5)
    assert rank_biserial_ci(1.0, 10, 0.95) == (None, None)  # every difference of one sign
    assert rank_biserial_ci(-0.6, 10, 0.95) == pytest.approx((-0.88369, 0.00608), abs=1e-5)
    assert rank_biserial_ci(0.5, 1) == (None, None)
