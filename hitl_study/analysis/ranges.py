"""The range of every scale a form scores, taken from the form's own definition (surveys/*.yaml).

What ``scores.csv`` may hold for a form follows from its items and its ``scoring`` rule (see
:func:`hitl_study.surveys.scoring.score_form`): ``per_item`` scores each numeric item (a Likert item
1..points, a scale item min..max, a numeric choice between its values); ``tlx`` scores each
subscale and ``tlx_raw``/``tlx_weighted`` (means of the subscales, so within their range);
``sus`` scores ``sus`` 0..100.
"""

from __future__ import annotations

from functools import lru_cache

from hitl_study.constants import SUS_SCORE, TLX_RAW, TLX_WEIGHTED
from hitl_study.errors import UserInputError

Range = tuple[float, float]


def _item_range(item) -> Range | None:
    if item.type == "likert":
        return 1.0, float(item.points)
    if item.type == "scale":
        return float(item.min), float(item.max)
    if item.type == "choice":
        numbers = [c.value for c in item.choices
                   if isinstance(c.value, int) and not isinstance(c.value, bool)]
        return (float(min(numbers)), float(max(numbers))) if numbers else None
    return None


def _form_ranges(form) -> dict[str, Range]:
    items = {item.id: _item_range(item) for item in form.items}
    items = {k: v for k, v in items.items() if v is not None}
    if form.scoring == "per_item":
        return items
    if form.scoring == "sus":
        return {SUS_SCORE: (0.0, 100.0)}
    if form.scoring == "tlx":
        subscales = {it.id: items[it.id] for it in form.items if it.type == "scale"}
        if not subscales:
            return {}
        whole = (min(r[0] for r in subscales.values()), max(r[1] for r in subscales.values()))
        return {**subscales, TLX_RAW: whole, TLX_WEIGHTED: whole}
    return {}


@lru_cache(maxsize=64)
def scale_ranges(form_name: str) -> dict[str, Range] | None:
    """Scale name -> (lowest, highest) score of the form registered as ``form_name``.

    Parameters
    ----------
    form_name : str
        The ``form`` column of scores.csv: a shipped form (``nasa_tlx``, ``sus``,
        ``likert_teleop``) or one a plugin registers.

    Returns
    -------
    dict or None
        None when no form of that name is registered (its scores cannot be range-checked).
    """
    from hitl_study.registry import FORMS
    from hitl_study.surveys import register_shipped_forms

    register_shipped_forms()
    try:  # by registered name only: a value in a data file never names a file to read
        factory = FORMS.get(form_name)
    except KeyError:
        return None
    try:
        return _form_ranges(factory())
    except UserInputError:  # a plugin's form that does not load cannot be checked against
        return None
