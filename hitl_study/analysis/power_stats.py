"""The analysis pipeline's tests, vectorised over many simulated studies at once (power analysis).

Each function computes, for a stack of ``S`` simulated studies, the p-value (and whatever decides
"significant") that the pipeline's function of the same name computes for one study:
:func:`rm_anova` as :func:`hitl_study.analysis.anova.rm_anova` (pingouin's two-way or one-way
repeated-measures ANOVA with the Greenhouse-Geisser correction), :func:`paired_t` as the paired t
post-hoc tests, :func:`cochran_q` and :func:`mcnemar_exact` as :mod:`hitl_study.analysis.binary`,
:func:`wilcoxon` as scipy's signed-rank test called by :mod:`hitl_study.analysis.likert`
(asymptotic, zeros dropped). ``tests/analysis/test_power.py`` checks that they give the
pipeline's numbers on simulated studies. Studies are complete by construction (every participant
has every cell), so no participant is dropped here.
"""

from __future__ import annotations

import numpy as np
from scipy import stats


def _gg_epsilon(wide: np.ndarray, contrasts: np.ndarray) -> np.ndarray:
    """Greenhouse-Geisser epsilon per study: tr(M)^2 / (d tr(M^2)), M = C' S C, capped at 1.

    ``wide`` is (S, n, k), ``contrasts`` (k, d) orthonormal; S is the covariance over
    participants (ddof 1), as pingouin's ``epsilon``.
    """
    d = contrasts.shape[1]
    if d <= 1:
        return np.ones(wide.shape[0])
    projected = wide @ contrasts  # (S, n, d): the covariance of these is C' S C
    centred = projected - projected.mean(axis=1, keepdims=True)
    m = np.einsum("sni,snj->sij", centred, centred) / (wide.shape[1] - 1)
    trace = np.trace(m, axis1=1, axis2=2)
    trace_sq = np.einsum("sij,sji->s", m, m)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.minimum(trace ** 2 / (d * trace_sq), 1.0)


def orthonormal_contrasts(k: int) -> np.ndarray:
    """(k, k-1) orthonormal contrasts, orthogonal to the grand mean (any such basis gives the same
    epsilon: the traces of M do not depend on it)."""
    q, _ = np.linalg.qr(np.column_stack([np.ones(k), np.eye(k)[:, :-1]]))
    return q[:, 1:]


def rm_anova(cells: np.ndarray) -> dict[str, dict[str, np.ndarray]]:
    """Repeated-measures ANOVA of cell means, method x task, for every study of the stack.

    Parameters
    ----------
    cells : numpy.ndarray
        (S, n, A, B): studies, participants, methods, tasks. ``B == 1`` is the one-way ANOVA
        (method only), as the pipeline runs with one task.

    Returns
    -------
    dict
        Effect (``method``, ``task``, ``method:task``) -> ``F, df1, df2, p, eps, p_gg`` (arrays of
        length S; ``p_gg`` is ``p`` where F is undefined, as the pipeline reports it).

    Notes
    -----
    Sums of squares as pingouin's ``rm_anova2`` (each effect tested against its interaction with
    participants); epsilon of a main effect from the participant means across the other factor, of
    the interaction from the Kronecker product of the factors' contrasts.
    """
    s, n, a, b = cells.shape
    grand = cells.mean(axis=(1, 2, 3), keepdims=True)
    dev = cells - grand
    m_s = dev.mean(axis=(2, 3))  # (S, n)
    m_a = dev.mean(axis=(1, 3))  # (S, A)
    m_b = dev.mean(axis=(1, 2))  # (S, B)
    m_ab = dev.mean(axis=1)  # (S, A, B)
    m_as = dev.mean(axis=3)  # (S, n, A)
    m_bs = dev.mean(axis=2)  # (S, n, B)
    ss_tot = (dev ** 2).sum(axis=(1, 2, 3))
    ss_s = a * b * (m_s ** 2).sum(axis=1)
    ss_a = b * n * (m_a ** 2).sum(axis=1)
    ss_b = a * n * (m_b ** 2).sum(axis=1)
    ss_ab = n * (m_ab ** 2).sum(axis=(1, 2)) - ss_a - ss_b
    ss_as = b * (m_as ** 2).sum(axis=(1, 2)) - ss_s - ss_a
    ss_bs = a * (m_bs ** 2).sum(axis=(1, 2)) - ss_s - ss_b
    ss_abs = ss_tot - ss_a - ss_b - ss_s - ss_ab - ss_as - ss_bs
    c_a, c_b = orthonormal_contrasts(a), orthonormal_contrasts(b) if b > 1 else None
    if b == 1:  # one-way: the error term is participants x method
        effects = {"method": (ss_a, a - 1, ss_as, (a - 1) * (n - 1),
                              _gg_epsilon(cells[..., 0], c_a))}
    else:
        effects = {
            "method": (ss_a, a - 1, ss_as, (a - 1) * (n - 1), _gg_epsilon(cells.mean(3), c_a)),
            "task": (ss_b, b - 1, ss_bs, (b - 1) * (n - 1), _gg_epsilon(cells.mean(2), c_b)),
            "method:task": (ss_ab, (a - 1) * (b - 1), ss_abs, (a - 1) * (b - 1) * (n - 1),
                            _gg_epsilon(cells.reshape(s, n, a * b), np.kron(c_a, c_b))),
        }
    return {name: _f_test(*terms) for name, terms in effects.items()}


def _f_test(ss: np.ndarray, df1: int, ss_err: np.ndarray, df2: int, eps: np.ndarray) -> dict:
    with np.errstate(invalid="ignore", divide="ignore"):
        f_value = (ss / df1) / (ss_err / df2)
    defined = np.isfinite(f_value)
    p = np.where(defined, stats.f.sf(f_value, df1, df2), np.nan)
    p_gg = np.where(defined & np.isfinite(eps), stats.f.sf(f_value, df1 * eps, df2 * eps), p)
    return {"F": f_value, "df1": df1, "df2": df2, "p": p, "eps": eps, "p_gg": p_gg}


def adjust(pvalues: np.ndarray, method: str) -> np.ndarray:
    """Holm / Bonferroni / no adjustment along the last axis; NaN p-values stay out of the family.

    As :func:`hitl_study.analysis.anova.adjust` (pingouin ``multicomp``), row by row.
    """
    p = np.asarray(pvalues, dtype=float)
    finite = np.isfinite(p)
    m = finite.sum(axis=-1, keepdims=True)
    if method == "none":
        return p
    if method == "bonferroni":
        return np.where(finite, np.minimum(p * m, 1.0), np.nan)
    order = np.argsort(np.where(finite, p, np.inf), axis=-1)
    sorted_p = np.take_along_axis(p, order, axis=-1)
    rank = np.arange(p.shape[-1])
    scaled = np.where(np.isfinite(sorted_p), (m - rank) * sorted_p, -np.inf)
    held = np.minimum(np.maximum.accumulate(scaled, axis=-1), 1.0)
    out = np.empty_like(p)
    np.put_along_axis(out, order, held, axis=-1)
    return np.where(finite, out, np.nan)


def paired_t(focal: np.ndarray, baseline: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two-sided paired t test per study; (S, n) each. Returns ``p`` and ``mean_diff``.

    ``p`` is NaN where the differences are constant (the pipeline gives no test then).
    """
    diff = focal - baseline
    n = diff.shape[-1]
    mean = diff.mean(axis=-1)
    # the pipeline's test: every difference within 1e-12 (relative) of the first
    spread = np.abs(diff - diff[..., :1]).max(axis=-1)
    constant = spread <= 1e-12 * np.maximum(1.0, np.abs(diff).max(axis=-1))
    with np.errstate(invalid="ignore", divide="ignore"):
        t = mean / (diff.std(axis=-1, ddof=1) / np.sqrt(n))
    p = 2 * stats.t.sf(np.abs(t), n - 1)
    return np.where(constant, np.nan, p), mean


def cochran_q(success: np.ndarray) -> np.ndarray:
    """Cochran's Q p-value per study; ``success`` (S, blocks, methods) of 0/1.

    NaN where every block is all-success or all-failure (Q is 0/0).
    """
    k = success.shape[-1]
    col = success.sum(axis=1)  # (S, k)
    row = success.sum(axis=2)  # (S, blocks)
    total = col.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        q = (k - 1) * (k * (col ** 2).sum(axis=1) - total ** 2) / (k * total - (row ** 2).sum(axis=1))
    return np.where(np.isfinite(q), stats.chi2.sf(q, k - 1), np.nan)


def mcnemar_exact(focal: np.ndarray, baseline: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact McNemar p per study (statsmodels' binomial form) and whether focal wins more often.

    ``focal``, ``baseline``: (S, blocks) of 0/1. p is 1 where the pairs never disagree.
    """
    b = ((focal > 0.5) & (baseline <= 0.5)).sum(axis=1)
    c = ((focal <= 0.5) & (baseline > 0.5)).sum(axis=1)
    p = np.minimum(2 * stats.binom.cdf(np.minimum(b, c), b + c, 0.5), 1.0)
    return np.where(b + c == 0, 1.0, p), b > c


def wilcoxon(focal: np.ndarray, baseline: np.ndarray, correction: bool) -> tuple[np.ndarray,
                                                                                np.ndarray]:
    """Wilcoxon signed-rank p (normal approximation, zero differences dropped) and whether the
    focal ranks higher (matched-pairs rank-biserial > 0); (S, n) each.

    p is NaN where every difference is zero (the pipeline gives no test). Ties get average ranks
    and the tie-corrected variance, as :func:`scipy.stats.wilcoxon` with ``method="asymptotic",
    zero_method="wilcox"``.
    """
    diff = focal - baseline
    nonzero = diff != 0
    magnitude = np.where(nonzero, np.abs(diff), np.inf)  # zeros rank last and are masked out
    ranks = stats.rankdata(magnitude, method="average", axis=-1)
    count = nonzero.sum(axis=-1).astype(float)
    r_plus = np.where(diff > 0, ranks, 0.0).sum(axis=-1)
    r_minus = np.where(diff < 0, ranks, 0.0).sum(axis=-1)
    ties = _tie_term(np.where(nonzero, np.abs(diff), np.nan))
    mean = count * (count + 1) / 4
    with np.errstate(invalid="ignore", divide="ignore"):
        se = np.sqrt((count * (count + 1) * (2 * count + 1) - ties / 2) / 24)
        z = (r_plus - mean) / se
        if correction:
            z = z - np.sign(z) * 0.5 / se
    p = 2 * stats.norm.sf(np.abs(z))
    return np.where(count > 0, p, np.nan), r_plus > r_minus


def _tie_term(values: np.ndarray) -> np.ndarray:
    """Sum of t^3 - t over groups of equal values per row (NaN ignored)."""
    ordered = np.sort(values, axis=-1)  # NaN last
    same = (ordered[:, 1:] == ordered[:, :-1])
    total = np.zeros(values.shape[0])
    run = np.ones(values.shape[0])
    for j in range(same.shape[1]):
        run = np.where(same[:, j], run + 1, run)
        ends = ~same[:, j] | (j == same.shape[1] - 1)
        total += np.where(ends, run ** 3 - run, 0.0)
        run = np.where(same[:, j], run, 1.0)
    return total
