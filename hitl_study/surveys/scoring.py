"""Scoring of questionnaire answers: Likert items, NASA-TLX (raw and weighted) and SUS.

Plain functions on plain values; :func:`score_form` applies a form's ``scoring`` rule to a mapping
of item id -> raw answer and returns scale name -> score.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterable, Mapping, Sequence
from itertools import combinations
from typing import Any

from hitl_study.constants import SUS_SCORE, TLX_RAW, TLX_WEIGHTED
from hitl_study.surveys.items import pair_members, unwrap
from hitl_study.surveys.schema import Form

TLX_PAIRS = 15
TLX_SUBSCALES = 6


def likert_item_score(raw: int, points: int, reverse: bool = False) -> float:
    """Score one Likert answer, reverse-coding it when asked.

    Parameters
    ----------
    raw : int
        The answer, 1..points.
    points : int
        Number of scale points (7 for the study's items).
    reverse : bool
        Whether the item is worded negatively.

    Returns
    -------
    float
        ``raw``, or ``points + 1 - raw`` when ``reverse`` (``8 - x`` on a 7-point item).

    Raises
    ------
    ValueError
        ``raw`` is not a whole number in 1..points.

    References
    ----------
    .. [1] Likert, R. (1932). A technique for the measurement of attitudes. Archives of
       Psychology, 140, 1-55.
    """
    if isinstance(raw, bool) or int(raw) != raw or not 1 <= raw <= points:
        raise ValueError(f"likert answer {raw!r} is not a whole number in 1..{points}")
    return float(points + 1 - raw if reverse else raw)


def _six(ratings: Sequence[float] | Mapping[str, float], what: str) -> list[float]:
    values = list(ratings.values()) if isinstance(ratings, Mapping) else list(ratings)
    if len(values) != TLX_SUBSCALES:
        raise ValueError(f"NASA-TLX needs {TLX_SUBSCALES} {what}, got {len(values)}")
    return [float(v) for v in values]


def tlx_raw(ratings: Sequence[float] | Mapping[str, float]) -> float:
    """Raw (unweighted) NASA-TLX: the mean of the six subscale ratings.

    Parameters
    ----------
    ratings : sequence of 6 floats, or mapping subscale -> rating
        Mental, Physical, Temporal Demand, Performance, Effort, Frustration, each 0..100.
        Performance runs Good (0) -> Poor (100) and is not reversed.

    Returns
    -------
    float
        Mean rating, 0..100.

    Notes
    -----
    :math:`\\mathrm{RTLX} = \\frac{1}{6} \\sum_i r_i`. Ratings 70/20/50/30/60/40 give 45.0.

    References
    ----------
    .. [1] Hart, S. G. (2006). NASA-Task Load Index (NASA-TLX); 20 years later. Proceedings of the
       Human Factors and Ergonomics Society Annual Meeting, 50(9), 904-908.
    """
    values = _six(ratings, "ratings")
    return sum(values) / len(values)


def tlx_weights_from_pairs(choices: Iterable[str], subscales: Sequence[str] | None = None
                           ) -> dict[str, int]:
    """Subscale weights from the 15 pairwise comparisons: how often each subscale was chosen.

    Parameters
    ----------
    choices : iterable of str
        The subscale chosen in each of the 15 comparisons.
    subscales : sequence of str, optional
        The six subscale names, in order; default: the order of first appearance in ``choices``
        (a subscale never chosen then cannot be listed, so pass them whenever you can).

    Returns
    -------
    dict
        Subscale -> weight (0..5); the weights sum to 15.

    Raises
    ------
    ValueError
        Not 15 choices, or a choice that is not one of ``subscales``.

    References
    ----------
    .. [1] Hart, S. G., & Staveland, L. E. (1988). Development of NASA-TLX (Task Load Index):
       Results of empirical and theoretical research. Advances in Psychology, 52, 139-183.
    """
    chosen = list(choices)
    if len(chosen) != TLX_PAIRS:
        raise ValueError(f"NASA-TLX weighting needs {TLX_PAIRS} pairwise choices, got {len(chosen)}")
    counts = Counter(chosen)
    names = list(subscales) if subscales is not None else list(dict.fromkeys(chosen))
    unknown = sorted(set(counts) - set(names))
    if unknown:
        raise ValueError(f"choices {unknown} are not subscales {names}")
    return {name: counts.get(name, 0) for name in names}


def tlx_weighted(ratings: Sequence[float] | Mapping[str, float],
                 weights: Sequence[int] | Mapping[str, int]) -> float:
    """Weighted NASA-TLX: the ratings weighted by the pairwise-comparison weights.

    Parameters
    ----------
    ratings : sequence of 6 floats, or mapping subscale -> rating
        Subscale ratings 0..100.
    weights : sequence of 6 ints, or mapping subscale -> weight
        Times each subscale was chosen in the 15 comparisons (0..5, summing to 15). Mappings are
        matched to ``ratings`` by name.

    Returns
    -------
    float
        :math:`\\sum_i w_i r_i / 15`, 0..100.

    Raises
    ------
    ValueError
        Not six of each, names that do not match, or weights that do not sum to 15.

    Notes
    -----
    Ratings 70/20/50/30/60/40 with weights 5/0/3/2/4/1 give 840 / 15 = 56.0.

    References
    ----------
    .. [1] Hart, S. G., & Staveland, L. E. (1988). Development of NASA-TLX (Task Load Index):
       Results of empirical and theoretical research. Advances in Psychology, 52, 139-183.
    """
    if isinstance(ratings, Mapping) and isinstance(weights, Mapping):
        if set(ratings) != set(weights):
            raise ValueError(f"weights {sorted(weights)} do not match ratings {sorted(ratings)}")
        weights = [weights[name] for name in ratings]
    r = _six(ratings, "ratings")
    w = _six(weights, "weights")
    if sum(w) != TLX_PAIRS or any(x < 0 or x > TLX_SUBSCALES - 1 for x in w):
        raise ValueError(f"NASA-TLX weights must be 0..5 and sum to {TLX_PAIRS}, got {w}")
    return sum(wi * ri for wi, ri in zip(w, r)) / TLX_PAIRS


def sus_score(items: Sequence[int]) -> float:
    """System Usability Scale score from the ten raw answers (1..5), in questionnaire order.

    Parameters
    ----------
    items : sequence of 10 ints
        Answers 1 (strongly disagree) .. 5 (strongly agree) to items 1..10.

    Returns
    -------
    float
        0..100.

    Raises
    ------
    ValueError
        Not ten answers, or one outside 1..5.

    Notes
    -----
    Odd (positively worded) items contribute ``x - 1``, even items ``5 - x``; the sum is
    multiplied by 2.5. All 3s give 50; ``[4, 2] * 5`` gives 75.

    References
    ----------
    .. [1] Brooke, J. (1996). SUS: a "quick and dirty" usability scale. In P. W. Jordan et al.
       (Eds.), Usability Evaluation in Industry (pp. 189-194). Taylor & Francis.
    """
    values = list(items)
    if len(values) != 10:
        raise ValueError(f"SUS needs 10 answers, got {len(values)}")
    for v in values:
        if isinstance(v, bool) or int(v) != v or not 1 <= v <= 5:
            raise ValueError(f"SUS answer {v!r} is not a whole number in 1..5")
    total = sum(v - 1 if i % 2 == 0 else 5 - v for i, v in enumerate(values))
    return total * 2.5


def item_score(item: Any, raw: Any) -> float | None:
    """Scored value of one answer (the ``score`` column of answers.csv).

    Parameters
    ----------
    item : item model or PresentedItem
        The item answered.
    raw : int, float or str
        The validated raw answer.

    Returns
    -------
    float or None
        Likert: :func:`likert_item_score` (reverse-coded where the item says so; SUS's even items
        are declared ``reverse``, so their score is ``6 - x``); scale: the rating; a choice with a
        numeric value: that value; pairwise, text and other choices: None.
    """
    item = unwrap(item)
    if item.type == "likert":
        return likert_item_score(raw, item.points, item.reverse)
    if item.type == "scale":
        return float(raw)
    if item.type == "choice" and isinstance(raw, int) and not isinstance(raw, bool):
        return float(raw)
    return None


# --------------------------------------------------------------------------- per form


def _require(form: Form, answers: Mapping[str, Any], ids: Iterable[str]) -> None:
    missing = [i for i in ids if i not in answers]
    if missing:
        raise ValueError(f"form {form.name!r}: no answer for {missing}")


def _score_per_item(form: Form, answers: Mapping[str, Any]) -> dict[str, float]:
    scores: dict[str, float] = {}
    for item in form.items:
        if item.id in answers:
            value = item_score(item, answers[item.id])
            if value is not None:
                scores[item.id] = value
    return scores


def _score_tlx(form: Form, answers: Mapping[str, Any]) -> dict[str, float]:
    subscales = [it.id for it in form.items if it.type == "scale"]
    _require(form, answers, subscales)
    ratings = {name: float(answers[name]) for name in subscales}
    scores = dict(ratings)
    scores[TLX_RAW] = tlx_raw(ratings)
    if form.comparisons is not None:
        pair_ids = {pair_id: pair for pair_id, pair in _pair_answers(form, answers)}
        if pair_ids:
            expected = {frozenset(p) for p in combinations(form.comparisons.of, 2)}
            given = {frozenset(pair) for pair in pair_ids.values()}
            if given != expected or len(pair_ids) != len(expected):
                raise ValueError(
                    f"form {form.name!r}: weighted TLX needs one answer to each of the "
                    f"{len(expected)} pairs, got {len(pair_ids)}"
                )
            choices = [answers[pair_id] for pair_id in pair_ids]
            weights = tlx_weights_from_pairs(choices, subscales)
            scores[TLX_WEIGHTED] = tlx_weighted(ratings, weights)
    return scores


def _pair_answers(form: Form, answers: Mapping[str, Any]) -> list[tuple[str, tuple[str, str]]]:
    found = []
    for item_id in answers:
        members = pair_members(item_id)
        if members is not None:
            found.append((item_id, members))
    return found


def _score_sus(form: Form, answers: Mapping[str, Any]) -> dict[str, float]:
    ids = [it.id for it in form.items]
    _require(form, answers, ids)
    return {SUS_SCORE: sus_score([answers[i] for i in ids])}


SCORERS: dict[str, Callable[[Form, Mapping[str, Any]], dict[str, float]]] = {
    "per_item": _score_per_item,
    "tlx": _score_tlx,
    "sus": _score_sus,
    "none": lambda form, answers: {},
}


def score_form(form: Form, answers: Mapping[str, Any]) -> dict[str, float]:
    """Apply the form's ``scoring`` rule to its answers.

    Parameters
    ----------
    form : Form
        The questionnaire.
    answers : mapping
        Item id -> validated raw answer (pairwise comparisons keyed by their presented ids,
        ``pair.<left>.<right>``).

    Returns
    -------
    dict
        Scale name -> score:

        - ``per_item`` (the Likert form): one entry per numeric item id, its scored
          (reverse-coded) value;
        - ``tlx``: ``tlx_raw`` (constants.TLX_RAW), ``tlx_weighted`` (constants.TLX_WEIGHTED)
          when the pairwise comparisons were answered, and each subscale's rating under its id;
        - ``sus``: ``sus`` (constants.SUS_SCORE), 0..100;
        - ``none``: empty.

    Raises
    ------
    ValueError
        An answer the rule needs is missing, or the comparisons are incomplete.
    """
    return SCORERS[form.scoring](form, answers)


__all__ = [
    "TLX_PAIRS", "likert_item_score", "tlx_raw", "tlx_weighted", "tlx_weights_from_pairs",
    "sus_score", "item_score", "score_form",
]
