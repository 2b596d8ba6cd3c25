"""Assumptions of the repeated-measures ANOVA: sphericity (as the ANOVA computed it) and normality.

Mauchly's test and the Greenhouse-Geisser epsilon are those :func:`anova.rm_anova` already holds
per effect (pingouin computes them with the ANOVA); they are gathered here, not recomputed. The
normality check is Shapiro-Wilk on the residuals of the model the ANOVA fits.
"""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
from scipy import stats

from hitl_study import constants as C
from hitl_study.analysis import names as N
from hitl_study.analysis.anova import _num


def residuals(complete: pd.DataFrame) -> np.ndarray:
    """Residuals of the additive-participant model ``value ~ participant + method * task``.

    Parameters
    ----------
    complete : pandas.DataFrame
        ``participant, method, task, value`` of complete participants (one row per cell).

    Returns
    -------
    numpy.ndarray
        :math:`y_{ijk} - \\bar y_{i..} - \\bar y_{.jk} + \\bar y_{...}` per row: what is left after
        the participant's level and the cell's mean, i.e. the pooled error of the within design.
    """
    value = complete[N.VALUE]
    subject = complete.groupby(C.PARTICIPANT)[N.VALUE].transform("mean")
    cell = complete.groupby([C.METHOD, C.TASK])[N.VALUE].transform("mean")
    return (value - subject - cell + value.mean()).to_numpy(dtype=float)


def assumptions(cells: pd.DataFrame, anova: dict) -> dict:
    """Sphericity per effect and Shapiro-Wilk on the residuals of one metric's RM ANOVA.

    Parameters
    ----------
    cells : pandas.DataFrame
        The metric's cell means (``participant, method, task, value``).
    anova : dict
        Its :func:`anova.rm_anova` result (gives the complete participants and Mauchly/epsilon).

    Returns
    -------
    dict
        ``sphericity``: list of ``{effect, df1, mauchly_W, mauchly_p, eps, sphericity}`` (an
        effect with 1 df has sphericity trivially; eps None: no variance); ``normality``: ``{test
        ("shapiro"), W, p, n}`` (n residuals; W and p None below 3 residuals or without
        variance); ``note`` says what the residuals are.

    Notes
    -----
    The residuals of one participant sum to zero, so they are not independent and the test is a
    descriptive check rather than an exact test; with large n it flags harmless departures.

    References
    ----------
    Shapiro, S. S. & Wilk, M. B. (1965). An analysis of variance test for normality (complete
    samples). Biometrika, 52(3/4), 591-611. Mauchly, J. W. (1940). Significance test for
    sphericity of a normal n-variate distribution. Ann. Math. Stat., 11(2), 204-209.
    """
    sphericity = [{N.EFFECT: e[N.EFFECT], "df1": e.get("df1"), "mauchly_W": e.get("mauchly_W"),
                   "mauchly_p": e.get("mauchly_p"), "eps": e.get("eps"),
                   "sphericity": e.get("sphericity")} for e in anova.get("effects", [])]
    complete = cells[cells[C.PARTICIPANT].isin(anova.get("participants", []))
                     & cells[C.METHOD].isin(anova["factors"][C.METHOD])
                     & cells[C.TASK].isin(anova["factors"][C.TASK])]
    resid = residuals(complete) if not complete.empty else np.array([])
    normality = {"test": "shapiro", "W": None, "p": None, "n": int(resid.size)}
    spread = float(np.ptp(resid)) if resid.size else 0.0
    if resid.size >= 3 and spread > 1e-12 * max(1.0, float(np.abs(complete[N.VALUE]).max())):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # scipy warns above 5000 values (p less exact)
            res = stats.shapiro(resid)
        normality.update(W=_num(res.statistic), p=_num(res.pvalue))
    return {"sphericity": sphericity, "normality": normality,
            "note": "Shapiro-Wilk on the residuals of value ~ participant + method × task "
                    "(complete participants)"}
