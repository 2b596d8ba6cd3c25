"""Answers from code (simulated participants), through the same validation and sink as a person's."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from hitl_study.surveys.items import PresentedItem, expand_items
from hitl_study.surveys.schema import Form
from hitl_study.surveys.scoring import score_form
from hitl_study.surveys.sink import AnswerSink
from hitl_study.surveys.validate import InvalidAnswer, validate_answer


def answer_programmatically(
    form: Form,
    answers: Mapping[str, Any],
    sink: AnswerSink,
    options: dict | None = None,
    seed: int = 0,
    synthetic: bool = True,
    response_times: Mapping[str, float] | float = 0.0,
    items: list[PresentedItem] | None = None,
) -> dict[str, float]:
    """Fill in a form with given answers, validated and saved exactly as typed ones are.

    Parameters
    ----------
    form : Form
        The questionnaire.
    answers : mapping
        Item id -> raw value for every presented item (``expand_items`` gives the ids, including
        the comparisons' ``pair.<left>.<right>``); a comparison's value is the chosen subscale id.
    sink : AnswerSink
        Where the answers go. Its ``synthetic`` attribute (set by its constructor), when it has
        one, must equal ``synthetic``.
    options : dict, optional
        The protocol's options for this form.
    seed : int
        Session seed.
    synthetic : bool
        The answers come from a simulated participant (the default).
    response_times : mapping or float
        Seconds per item id, or one value for all.
    items : list of PresentedItem, optional
        The expanded items, when the caller already has them.

    Returns
    -------
    dict
        The form's scores, also passed to ``sink.finish``.

    Raises
    ------
    InvalidAnswer
        A missing, unexpected or invalid answer (nothing is saved in that case).
    ValueError
        The sink is already finished, or its synthetic flag differs.
    """
    _check_sink(form, sink, synthetic)
    items = items if items is not None else expand_items(form, options, seed)
    _check_answered_items(form, items, answers)
    # Validate everything before saving anything, so a bad answer leaves the sink untouched.
    values = {it.id: validate_answer(it, answers[it.id]) for it in items}
    for presented in items:
        sink.save(presented.id, values[presented.id], _seconds(response_times, presented.id))
    scores = score_form(form, values)
    sink.finish(scores)
    return scores


def _check_sink(form: Form, sink: AnswerSink, synthetic: bool) -> None:
    """Refuse a sink flagged otherwise than ``synthetic``, or one already finished."""
    sink_flag = getattr(sink, "synthetic", None)
    if sink_flag is not None and bool(sink_flag) != synthetic:
        raise ValueError(f"sink is synthetic={sink_flag}, answers are synthetic={synthetic}")
    if sink.is_finished():
        raise ValueError(f"form {form.name!r} is already finished in this sink")


def _check_answered_items(form: Form, items: list[PresentedItem],
                          answers: Mapping[str, Any]) -> None:
    """Refuse an answer to an item not presented, then a presented item without an answer."""
    unexpected = sorted(set(answers) - {it.id for it in items})
    if unexpected:
        raise InvalidAnswer(f"form {form.name!r} presents no item {unexpected[0]!r}",
                            key=unexpected[0])
    missing = [it.id for it in items if it.id not in answers]
    if missing:
        raise InvalidAnswer(f"no answer for item {missing[0]!r}", key=missing[0])


def _seconds(response_times: Mapping[str, float] | float, item_id: str) -> float:
    """An item's response time: the one value for all, or the item's own (0 when not given)."""
    seconds = (response_times if isinstance(response_times, (int, float))
               else response_times.get(item_id, 0.0))
    return float(seconds)
