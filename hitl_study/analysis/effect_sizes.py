"""Confidence intervals of effect sizes: partial eta squared, paired Hedges g, rank-biserial r.

Levels (docs/analysis.md, "Effect sizes and their intervals"): partial eta squared gets a
100(1 - 2 alpha) % interval (90 % at alpha .05), because the F test is one-sided and a two-sided
95 % interval on eta squared could exclude 0 while the test is not significant (Steiger 2004);
the paired effects get 100(1 - alpha) % intervals.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pingouin as pg
from scipy import optimize, stats


def _ncf_cdf(f_value: float, df1: float, df2: float, nc: float) -> float:
    """P(F' <= f_value) under a noncentral F; the central F at ``nc = 0`` (scipy's ncf needs nc > 0)."""
    if nc <= 0:
        return float(stats.f.cdf(f_value, df1, df2))
    return float(stats.ncf.cdf(f_value, df1, df2, nc))


def _solve_nc(f_value: float, df1: float, df2: float, target: float) -> float:
    """The noncentrality at which P(F' <= f_value) = ``target`` (0 when even nc = 0 is below it)."""
    if _ncf_cdf(f_value, df1, df2, 0.0) <= target:
        return 0.0
    high = max(10.0, f_value * df1 * 2)
    while _ncf_cdf(f_value, df1, df2, high) > target:  # the cdf falls as nc grows
        high *= 2
    return float(optimize.brentq(lambda nc: _ncf_cdf(f_value, df1, df2, nc) - target, 0.0, high,
                                 xtol=1e-10))


def np2_ci(f_value: float | None, df1: float, df2: float,
           level: float = 0.90) -> tuple[float | None, float | None]:
    """Confidence interval of partial eta squared by inverting the noncentral F distribution.

    Parameters
    ----------
    f_value : float or None
        The observed F (None or not finite gives ``(None, None)``).
    df1, df2 : float
        Effect and error degrees of freedom (uncorrected).
    level : float
        Coverage, 0.90 by default (see the module docstring).

    Returns
    -------
    (low, high) : tuple of float

    Notes
    -----
    The limits of the noncentrality parameter solve
    :math:`P(F' \\le F \\mid \\lambda_L) = (1 + \\text{level}) / 2` and
    :math:`P(F' \\le F \\mid \\lambda_U) = (1 - \\text{level}) / 2` (0 when the central F is
    already past the target), and convert as :math:`\\eta_p^2 = \\lambda / (\\lambda + df_1 + df_2
    + 1)`, the conversion of MBESS ``conf.limits.ncf`` + apaTables ``get.ci.partial.eta.squared``.

    References
    ----------
    Steiger, J. H. (2004). Beyond the F test: effect size confidence intervals and tests of close
    fit in the analysis of variance and contrast analysis. Psychological Methods, 9(2), 164-182.
    Smithson, M. (2003). Confidence Intervals. Sage (QASS 140).
    """
    if f_value is None or not math.isfinite(f_value) or f_value < 0 or not 0 < level < 1:
        return None, None  # level <= 0 when alpha >= .5: no interval
    n_total = df1 + df2 + 1
    low = _solve_nc(f_value, df1, df2, (1 + level) / 2)
    high = _solve_nc(f_value, df1, df2, (1 - level) / 2)
    return low / (low + n_total), high / (high + n_total)


def hedges_g_ci(focal: np.ndarray, baseline: np.ndarray,
                level: float = 0.95) -> tuple[float | None, float | None, float | None]:
    """Paired Hedges g of focal - baseline and its confidence interval (pingouin).

    Returns
    -------
    (g, low, high) : tuple of float
        None for fewer than 2 pairs or no variance.

    Notes
    -----
    ``g`` is pingouin's paired Hedges g: the mean difference over the root mean of the two
    variances (Cumming 2012's d_av), times the small-sample correction. The interval is
    :func:`pingouin.compute_esci` with ``paired=True``: the normal-theory approximation
    :math:`SE = \\sqrt{1/n + g^2 / (2n)}` with a t critical value on n - 1 df (Hedges & Olkin 1985),
    not the noncentral-t interval JASP gives (they differ slightly at small n).
    """
    focal, baseline = np.asarray(focal, float), np.asarray(baseline, float)
    n = focal.size
    if n < 2 or (focal.var(ddof=1) + baseline.var(ddof=1)) == 0:
        return None, None, None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        g = float(pg.compute_effsize(focal, baseline, paired=True, eftype="hedges"))
        low, high = pg.compute_esci(stat=g, nx=n, ny=n, paired=True, eftype="cohen",
                                    confidence=float(level), decimals=12)
    return g, float(low), float(high)


def rank_biserial_ci(rbc: float | None, n_nonzero: int,
                     level: float = 0.95) -> tuple[float | None, float | None]:
    """Confidence interval of the matched-pairs rank-biserial correlation (Fisher z).

    Parameters
    ----------
    rbc : float or None
    n_nonzero : int
        Pairs that enter the signed-rank statistic (non-zero differences).

    Returns
    -------
    (low, high) : tuple of float

    Notes
    -----
    :math:`z = \\operatorname{atanh}(r)` with :math:`SE = \\sqrt{2(2n + 1) / (3n(n + 1))}`, the
    standard deviation of :math:`r = 4T^+/(n(n+1)) - 1` under the null hypothesis, and the limits
    :math:`\\tanh(z \\pm z_{(1+level)/2} SE)`: the interval R's ``effectsize::rank_biserial``
    gives for paired data. ``|r| = 1`` (every difference of one sign) is clipped to
    :math:`\\pm(1 - 10^{-9})` before the transform, so the interval ends just short of 1.

    References
    ----------
    Kerby, D. S. (2014). The simple difference formula: an approach to teaching nonparametric
    correlation. Comprehensive Psychology, 3, 11.IT.3.1.
    """
    if rbc is None or n_nonzero < 2 or abs(rbc) >= 1:
        return None, None
    z = math.atanh(float(rbc))
    se = math.sqrt(2 * (2 * n_nonzero + 1) / (3 * n_nonzero * (n_nonzero + 1)))
    crit = float(stats.norm.ppf((1 + level) / 2))
    return math.tanh(z - crit * se), math.tanh(z + crit * se)
