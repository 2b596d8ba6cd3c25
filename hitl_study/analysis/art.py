"""The aligned rank transform (ART) for a two-way within-participant design (method x task).

For each effect the response is aligned (everything but that effect is stripped out), the aligned
values are ranked, and the full-factorial repeated-measures ANOVA is run on those ranks; only the
row of the effect the ranks were aligned for is kept (Wobbrock et al. 2011). pingouin has no ART.
"""

from __future__ import annotations

import pandas as pd

from hitl_study import constants as C
from hitl_study.analysis import names as N
from hitl_study.analysis.anova import rm_anova

ALIGNED = "aligned"
RANK = "rank"
TIE_GRAIN = 1e-9  # aligned values closer than this times the response's range are tied


def effect_names(factors: list[str]) -> list[str]:
    """The effects of a full factorial of one or two factors: ``a``, ``b``, ``a:b``."""
    return [*factors, ":".join(factors)] if len(factors) == 2 else list(factors)


def _estimate(data: pd.DataFrame, dv: str, factors: list[str], effect: str) -> pd.Series:
    """Each row's estimated effect ``effect`` (a marginal or interaction deviation), as in ART."""
    grand = data[dv].mean()

    def marginal(factor: str) -> pd.Series:
        return data.groupby(factor)[dv].transform("mean") - grand

    if ":" not in effect:
        return marginal(effect)
    cell = data.groupby(factors)[dv].transform("mean") - grand
    return cell - marginal(factors[0]) - marginal(factors[1])


def align_and_rank(data: pd.DataFrame, dv: str, factors: list[str]) -> dict[str, pd.DataFrame]:
    """Aligned values and their ranks for each effect of a full factorial of fixed factors.

    Parameters
    ----------
    data : pandas.DataFrame
        One row per observation (here: participant x method x task cell means).
    dv : str
        Response column.
    factors : list of str
        One or two factor columns.

    Returns
    -------
    dict
        Effect (``a``, ``b``, ``a:b``) -> a copy of ``data`` with ``aligned`` and ``rank``
        columns (average ranks for ties, 1 = smallest).

    Notes
    -----
    With cell means :math:`\\bar y_{jk}`, marginal means :math:`\\bar y_{j.}, \\bar y_{.k}` and grand
    mean :math:`\\bar y`: residual :math:`r = y - \\bar y_{jk}`; aligned for A :math:`r + (\\bar
    y_{j.} - \\bar y)`, for B :math:`r + (\\bar y_{.k} - \\bar y)`, for A:B :math:`r + (\\bar y_{jk} -
    \\bar y_{j.} - \\bar y_{.k} + \\bar y)`. Subjects are not part of the alignment (as in ARTool,
    which aligns by the fixed effects only).

    References
    ----------
    Wobbrock, J. O., Findlater, L., Gergle, D. & Higgins, J. J. (2011). The aligned rank transform
    for nonparametric factorial analyses using only ANOVA procedures. CHI '11, 143-146.
    """
    residual = data[dv] - data.groupby(factors)[dv].transform("mean")
    # values equal in exact arithmetic differ in the last bits after the subtractions; ranked as
    # they are, ties would be broken by rounding noise (ARTool's reference ranks tie them)
    grain = TIE_GRAIN * max(float(data[dv].max() - data[dv].min()), 1e-300)
    out = {}
    for effect in effect_names(factors):
        aligned = residual + _estimate(data, dv, factors, effect)
        rank = (aligned / grain).round().rank(method="average")
        out[effect] = data.assign(**{ALIGNED: aligned, RANK: rank})
    return out


def art_anova(cells: pd.DataFrame, metric: str, methods: list[str], tasks: list[str]) -> dict:
    """ART ANOVA of per-participant cell means, method x task (method alone with one task).

    Participants lacking a cell are dropped listwise first (by :func:`anova.rm_anova`, which
    lists them), so every effect is aligned on the same complete participants.

    Returns
    -------
    dict
        The keys of :func:`anova.rm_anova` with ``test = "art_anova"``; each effect comes from the
        RM ANOVA of the ranks aligned for it and keeps ``F, df1, df2, p, np2`` (partial eta
        squared of the ranks). ``eps``, the corrected p and Mauchly's test are None: as ARTool,
        the F tests on aligned ranks are reported uncorrected.
    """
    base = rm_anova(cells, metric, methods, tasks)  # complete cases, dropped list, layout checks
    result = {**base, "test": "art_anova", "effects": [], "on": "aligned ranks"}
    if base.get("error"):
        return result
    complete = cells[cells[C.PARTICIPANT].isin(base["participants"])
                     & cells[C.METHOD].isin(methods) & cells[C.TASK].isin(tasks)]
    factors = [C.METHOD, C.TASK] if len(tasks) > 1 else [C.METHOD]
    for effect, ranked in align_and_rank(complete, N.VALUE, factors).items():
        on_ranks = rm_anova(ranked.drop(columns=N.VALUE).rename(columns={RANK: N.VALUE}),
                            metric, methods, tasks)
        row = next((e for e in on_ranks["effects"] if e[N.EFFECT] == effect), None)
        if row is None:
            result["error"] = on_ranks.get("error") or "not computable on the aligned ranks"
            result["effects"] = []
            return result
        result["effects"].append({**row, "eps": None, "p_gg": row["p"], "df1_gg": None,
                                  "df2_gg": None, "ng2": None, "mauchly_W": None,
                                  "mauchly_p": None, "sphericity": None})
    return result
