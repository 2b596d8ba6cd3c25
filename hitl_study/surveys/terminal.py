"""Administer a form at the terminal, one item per screen, every confirmed answer saved at once.

Line based (rich output, plain line input), so it works in any terminal, over ssh and through a
pseudo-terminal in tests. The participant types an answer and Enter; ``<`` goes back one item; a
review screen lists every answer before the final confirmation.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from rich.console import Console
from rich.text import Text

from hitl_study.errors import UserInputError
from hitl_study.surveys.items import PresentedItem, expand_items
from hitl_study.surveys.render import show_item, show_review
from hitl_study.surveys.schema import Form
from hitl_study.surveys.scoring import score_form
from hitl_study.surveys.sink import AnswerSink
from hitl_study.surveys.validate import InvalidAnswer, validate_answer

BACK = "<"
CONFIRM_WORDS = ("y", "yes")
PROMPT = "> "


class FormInterrupted(Exception):
    """The participant stopped before confirming: end of input (EOF) or Ctrl-C.

    Every answer confirmed so far is already in the sink; administering the same form with the
    same sink again resumes at the first unanswered item.

    Attributes
    ----------
    reason : str
        ``"eof"`` or ``"keyboard_interrupt"``.
    answered, total : int
        Items answered so far and items in the form.
    """

    def __init__(self, reason: str, answered: int, total: int) -> None:
        self.reason = reason
        self.answered = answered
        self.total = total
        what = "end of input" if reason == "eof" else "interrupted (Ctrl-C)"
        super().__init__(f"form not finished: {what} after {answered} of {total} items")


class _Back(Exception):
    """The participant typed ``<``."""


_KEEP = object()


def _first_unanswered(items: list[PresentedItem], answers: dict[str, Any]) -> int:
    for index, presented in enumerate(items):
        if presented.id not in answers:
            return index
    return len(items)


def _ask(console: Console, read: Callable[[str], str], form: Form, presented: PresentedItem,
         total: int, current: Any, clock: Callable[[], float]) -> tuple[Any, float]:
    """Ask one item until a valid answer (or ``<``); returns (value or _KEEP, seconds taken)."""
    show_item(console, form, presented, total, current)
    start = clock()
    while True:
        text = read(PROMPT)
        stripped = text.strip()
        if stripped == BACK:
            raise _Back
        if stripped == "" and current is not None:
            return _KEEP, clock() - start
        try:
            value = validate_answer(presented, text)
        except InvalidAnswer as exc:
            console.print(Text(f"Not accepted: {exc.message}", style="bold red"))
            continue
        return value, clock() - start


def _review(console: Console, read: Callable[[str], str], form: Form,
            items: list[PresentedItem], answers: dict[str, Any]) -> int | None:
    """The confirmation screen: None to finish, or the index of the item to change."""
    show_review(console, form, items, answers)
    while True:
        text = read(PROMPT).strip().lower()
        if text in CONFIRM_WORDS:
            return None
        if text == BACK:
            return len(items) - 1
        if text.isdigit() and 1 <= int(text) <= len(items):
            return int(text) - 1
        console.print(Text(
            f"Not accepted: type y to finish, or a number from 1 to {len(items)}", style="bold red"
        ))


def administer(
    form: Form,
    sink: AnswerSink,
    options: dict | None = None,
    seed: int = 0,
    *,
    console: Console | None = None,
    input_fn: Callable[[str], str] | None = None,
    clock: Callable[[], float] = time.monotonic,
    items: list[PresentedItem] | None = None,
) -> dict[str, float]:
    """Ask a form's items at the terminal, saving each answer through ``sink`` as it is given.

    Parameters
    ----------
    form : Form
        The questionnaire.
    sink : AnswerSink
        Where answers go; its stored answers are the starting point (resume).
    options : dict, optional
        The protocol's options for this form (``{"weighted": True}``).
    seed : int
        Session seed (comparison order and sides); must be the seed of any stored answers.
    console : rich.console.Console, optional
        Output; default a new Console on stdout.
    input_fn : callable, optional
        ``input_fn(prompt) -> line``; default ``console.input``. Raises EOFError at end of input.
    clock : callable
        Seconds, for response times (``time.monotonic``).
    items : list of PresentedItem, optional
        The expanded items, when the caller already has them (``expand_items(form, options,
        seed)`` otherwise).

    Returns
    -------
    dict
        The form's scores (see :func:`~hitl_study.surveys.scoring.score_form`), also passed to
        ``sink.finish``.

    Raises
    ------
    FormInterrupted
        End of input or Ctrl-C before the final confirmation; answers so far are kept.
    UserInputError
        The sink holds answers to items this form, options and seed do not present.

    Notes
    -----
    The response time of an item runs from the moment it is shown to the moment a valid answer
    is accepted (refused attempts included). Going back and changing an answer replaces it and
    its response time; keeping it with Enter changes nothing. The run starts at the first
    unanswered item; with every item answered, at the review screen.
    """
    console = console or Console(highlight=False)
    read = input_fn or (lambda prompt: console.input(prompt))
    items = items if items is not None else expand_items(form, options, seed)
    return _resume(console, read, form, items, sink, clock)


def _stored_answers(form: Form, items: list[PresentedItem], sink: AnswerSink) -> dict[str, Any]:
    """The sink's raw answers by item id, refused when ``items`` do not include them all."""
    answers = {item_id: stored.raw for item_id, stored in sink.answered().items()}
    stray = sorted(set(answers) - {it.id for it in items})
    if stray:
        raise UserInputError(
            f"stored answers to {stray} do not belong to form {form.name!r} with these options "
            "and seed (was it started with another --seed or option?)"
        )
    return answers


def _greet(console: Console, form: Form, answered: int, total: int) -> None:
    """Say how far a resumed form got, or show the form's instructions on a fresh start."""
    if answered:
        console.print(Text(f"Resuming: {answered} of {total} items already answered.",
                           style="yellow"))
    elif form.instructions:
        console.print(Text(form.instructions))


def _resume(console: Console, read: Callable[[str], str], form: Form,
            items: list[PresentedItem], sink: AnswerSink,
            clock: Callable[[], float]) -> dict[str, float]:
    """Administer ``items`` from where ``sink`` left off (see :func:`administer`)."""
    answers = _stored_answers(form, items, sink)
    if sink.is_finished():
        return score_form(form, answers)
    _greet(console, form, len(answers), len(items))
    try:
        return _navigate(console, read, form, items, answers, sink, clock)
    except EOFError:
        raise FormInterrupted("eof", len(answers), len(items)) from None
    except KeyboardInterrupt:
        raise FormInterrupted("keyboard_interrupt", len(answers), len(items)) from None


def _navigate(console: Console, read: Callable[[str], str], form: Form,
              items: list[PresentedItem], answers: dict[str, Any], sink: AnswerSink,
              clock: Callable[[], float]) -> dict[str, float]:
    """Show items and the review screen until the participant confirms, saving each new answer.

    ``answers`` is updated in place, so that an interruption can say how many were given.
    """
    index = _first_unanswered(items, answers)
    return_to_review = False
    while True:
        if index >= len(items):
            choice = _review(console, read, form, items, answers)
            if choice is None:
                scores = score_form(form, answers)
                sink.finish(scores)
                console.print(Text("Thank you. Your answers are saved.", style="bold green"))
                return scores
            index, return_to_review = choice, True
            continue
        presented = items[index]
        try:
            value, seconds = _ask(console, read, form, presented, len(items),
                                  answers.get(presented.id), clock)
        except _Back:
            if index == 0:
                console.print(Text("This is the first item.", style="yellow"))
            index, return_to_review = max(index - 1, 0), False
            continue
        if value is not _KEEP:
            sink.save(presented.id, value, seconds)
            answers[presented.id] = value
        index = len(items) if return_to_review else index + 1
        return_to_review = False
