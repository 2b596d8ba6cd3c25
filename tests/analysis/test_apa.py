"""Golden APA strings (APA 7th ed. section 6.36: no leading zero for bounded values, p < .001)."""

from __future__ import annotations

import pytest

from hitl_study.analysis import apa

RM_ANOVA2_INTERACTION = {"F": 12.63227, "df1": 2.0, "df2": 18.0, "p": 0.000373, "eps": 0.727166,
                         "p_gg": 0.001708, "df1_gg": 1.454332, "df2_gg": 13.088988, "np2": 0.583955}


def test_anova_effect_golden():
    assert apa.anova_effect(RM_ANOVA2_INTERACTION) == \
        "F(1.45, 13.09) = 12.63, p = .002, ηp² = .58, ε = .73"
    two_levels = {"F": 33.85228, "df1": 1.0, "df2": 9.0, "p": 0.000254, "eps": 1.0, "p_gg": 0.000254,
                  "df1_gg": 1.0, "df2_gg": 9.0, "np2": 0.789976}
    assert apa.anova_effect(two_levels) == "F(1, 9) = 33.85, p < .001, ηp² = .79"


@pytest.mark.parametrize("p, text", [
    (0.0004, "p < .001"), (0.001, "p = .001"), (0.0346, "p = .035"), (0.05, "p = .050"),
    (0.5, "p = .500"), (0.9995, "p > .999"), (None, "p = n/a"), (float("nan"), "p = n/a"),
])
def test_p_values(p, text):
    assert apa.p_value(p) == text


def test_bounded_and_dof():
    assert apa.bounded(0.584) == ".58"
    assert apa.bounded(-0.25) == "-.25"
    assert apa.bounded(1.0) == "1.00"
    assert apa.dof(2.0) == "2" and apa.dof(13.088988) == "13.09"
    assert apa.short(0.05) == ".05" and apa.short(0.001) == ".001"


def test_other_tests_golden():
    assert apa.cochran({"Q": 6.705882, "df": 2, "p": 0.034981}) == "Q(2) = 6.71, p = .035"
    assert apa.friedman({"Q": 2.0, "df": 2, "p": 0.367879, "W": 0.083333}) == \
        "χ²(2) = 2.00, p = .368, W = .08"
    assert apa.wilcoxon({"W": 3.5, "p": 0.0197, "p_adj": 0.0394, "rbc": 0.8718}) == \
        "W = 3.50, p = .039, r = .87"
    assert apa.paired_t({"t": -3.2104, "df": 11, "p": 0.0042, "p_adj": 0.0084, "dz": -0.9268}) == \
        "t(11) = -3.21, p = .008, dz = -0.93"
    assert apa.mcnemar({"b": 9, "c": 2, "p": 0.0654, "p_adj": 0.0654}) == \
        "exact McNemar, b = 9, c = 2, p = .065"
