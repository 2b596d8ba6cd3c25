"""APA-style result strings: ``F(1.45, 13.09) = 12.63, p = .002, ηp² = .58, ε = .73``.

Statistics that cannot exceed 1 in magnitude (p, eta squared, epsilon, W, r) lose the leading zero;
p below .001 is written ``p < .001`` (American Psychological Association, 2020, section 6.36).
"""

from __future__ import annotations

import math

MISSING = "n/a"
NOT_COMPUTABLE = "not computable"


def _ok(value) -> bool:
    return value is not None and not (isinstance(value, float) and math.isnan(value))


def bounded(value: float | None, decimals: int = 2) -> str:
    """A value in [-1, 1] without the leading zero: ``0.584 -> '.58'``, ``-0.25 -> '-.25'``."""
    if not _ok(value):
        return MISSING
    text = f"{value:.{decimals}f}"
    return text.replace("0.", ".", 1) if text.lstrip("-").startswith("0.") else text


def number(value: float | None, decimals: int = 2) -> str:
    """A plain statistic with ``decimals`` digits (keeps the leading zero)."""
    return f"{value:.{decimals}f}" if _ok(value) else MISSING


def dof(value: float | None) -> str:
    """Degrees of freedom: integers as ``2``, corrected ones with two decimals (``13.09``)."""
    if not _ok(value):
        return MISSING
    return str(int(round(value))) if abs(value - round(value)) < 1e-9 else f"{value:.2f}"


def p_value(p: float | None) -> str:
    """``p = .002``, ``p < .001``, ``p > .999``; three decimals, no leading zero."""
    if not _ok(p):
        return f"p = {MISSING}"
    if p < 0.001:
        return "p < .001"
    if p > 0.999:
        return "p > .999"
    return f"p = {bounded(p, 3)}"


def anova_effect(effect: dict) -> str:
    """One ANOVA effect: Greenhouse-Geisser df and p with ε when the effect has more than 1 df.

    With ``np2_ci_level`` (and ``np2_ci_low``, ``np2_ci_high``) the interval of ηp² follows it:
    ``..., ηp² = .58, 90% CI [.20, .72], ε = .73``.

    Parameters
    ----------
    effect : dict
        Keys ``F, df1, df2, p, eps, p_gg, df1_gg, df2_gg, np2`` (see :func:`anova.rm_anova`).

    Examples
    --------
    >>> anova_effect({"F": 12.632, "df1": 2, "df2": 18, "p": .000373, "eps": .727, "p_gg": .00171,
    ...               "df1_gg": 1.454, "df2_gg": 13.089, "np2": .584})
    'F(1.45, 13.09) = 12.63, p = .002, ηp² = .58, ε = .73'
    """
    if not _ok(effect.get("F")):
        return f"{NOT_COMPUTABLE} (no variance within participants to test against)"
    corrected = _ok(effect.get("eps")) and effect["df1"] > 1
    if corrected:
        head = f"F({dof(effect['df1_gg'])}, {dof(effect['df2_gg'])})"
        p = effect["p_gg"]
    else:
        head = f"F({dof(effect['df1'])}, {dof(effect['df2'])})"
        p = effect["p"]
    text = f"{head} = {number(effect['F'])}, {p_value(p)}, ηp² = {bounded(effect['np2'])}"
    if effect.get("np2_ci_level") is not None:
        text += f", {interval(effect['np2_ci_low'], effect['np2_ci_high'], effect['np2_ci_level'])}"
    return f"{text}, ε = {bounded(effect['eps'])}" if corrected else text


def paired_t(entry: dict) -> str:
    """``t(11) = -3.21, p = .008, dz = -0.93`` (p adjusted when a correction was applied).

    Without a t value (too few pairs, zero variance of the differences): ``not computable
    (reason)``, with no p.
    """
    if not _ok(entry.get("t")):
        return f"{NOT_COMPUTABLE} ({entry.get('note') or 'too few pairs'})"
    p = entry.get("p_adj", entry["p"])
    return (f"t({dof(entry['df'])}) = {number(entry['t'])}, {p_value(p)}, "
            f"dz = {number(entry['dz'])}")


def cochran(entry: dict) -> str:
    """``Q(2) = 6.71, p = .035``; ``not computable (...)`` when Q is undefined."""
    if not _ok(entry.get("Q")):
        return f"Q {NOT_COMPUTABLE} (too few complete blocks, or success does not vary)"
    return f"Q({dof(entry['df'])}) = {number(entry['Q'])}, {p_value(entry['p'])}"


def mcnemar(entry: dict) -> str:
    """``exact McNemar, b = 9, c = 2, p = .065`` (b: focal only succeeded, c: baseline only)."""
    p = entry.get("p_adj", entry["p"])
    if not _ok(entry.get("p")):
        return f"exact McNemar {NOT_COMPUTABLE} (no blocks with both methods)"
    return f"exact McNemar, b = {entry['b']}, c = {entry['c']}, {p_value(p)}"


def friedman(entry: dict) -> str:
    """``χ²(2) = 2.00, p = .368, W = .08``; ``not computable (...)`` when Q is undefined."""
    if not _ok(entry.get("Q")):
        return f"χ² {NOT_COMPUTABLE} (too few complete participants, or all ranks tied)"
    return (f"χ²({dof(entry['df'])}) = {number(entry['Q'])}, {p_value(entry['p'])}, "
            f"W = {bounded(entry['W'])}")


def wilcoxon(entry: dict) -> str:
    """``W = 3.50, p = .027, r = .75`` (r: matched-pairs rank-biserial correlation)."""
    if entry.get("note"):
        return entry["note"]
    if not _ok(entry.get("W")):
        return f"{NOT_COMPUTABLE} (fewer than 2 pairs)"
    p = entry.get("p_adj", entry["p"])
    return f"W = {number(entry['W'])}, {p_value(p)}, r = {bounded(entry['rbc'])}"


def interval(low: float | None, high: float | None, level: float, unit_bounded: bool = True) -> str:
    """``90% CI [.63, .86]`` (bounded values lose the leading zero; ``unit_bounded=False`` keeps it).

    Examples
    --------
    >>> interval(0.0117, 0.2801, 0.90)
    '90% CI [.01, .28]'
    >>> interval(-1.935, -0.312, 0.95, unit_bounded=False)
    '95% CI [-1.94, -0.31]'
    """
    if not (_ok(low) and _ok(high)):
        return f"{round(level * 100):g}% CI {MISSING}"
    fmt = bounded if unit_bounded else number
    return f"{level * 100:g}% CI [{fmt(low)}, {fmt(high)}]"


def short(value: float) -> str:
    """A bounded value as written in a spec (``0.05 -> '.05'``), no fixed decimals."""
    text = f"{value:g}"
    return text.replace("0.", ".", 1) if text.lstrip("-").startswith("0.") else text
