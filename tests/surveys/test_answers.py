"""Answer validation, the JSON sink, programmatic answers and in-process administration."""

from __future__ import annotations

import io
import json

import pytest
from hypothesis import given
from hypothesis import strategies as st
from rich.console import Console

from hitl_study.constants import TLX_RAW, TLX_WEIGHTED
from hitl_study.errors import UserInputError
from hitl_study.surveys import (
    FormInterrupted,
    InvalidAnswer,
    JsonFileSink,
    StoredAnswer,
    AnswerSink,
    administer,
    answer_programmatically,
    expand_items,
    load_form,
    validate_answer,
)

LIKERT = load_form("likert_teleop")
TLX = load_form("nasa_tlx")
MENTAL = TLX.item("mental")
CONFIDENCE = LIKERT.item("Confidence")


@pytest.mark.parametrize(
    ("item", "given", "message"),
    [
        (CONFIDENCE, "8", "8 is out of range: type a whole number from 1 to 7"),
        (CONFIDENCE, "0", "out of range"),
        (CONFIDENCE, "3.5", "not a whole number"),
        (CONFIDENCE, "abc", "'abc' is not a number"),
        (CONFIDENCE, "   ", "no answer given"),
        (CONFIDENCE, "nan", "not a number"),
        (CONFIDENCE, True, "expected a number"),
        (MENTAL, "37", "37 is not on a step of 5: choose 35 or 40"),
        (MENTAL, 37.5, "not on a step of 5"),
        (MENTAL, "105", "out of range: type a number from 0 to 100 in steps of 5"),
        (MENTAL, "-5", "out of range"),
        (MENTAL, "", "no answer given"),
    ],
)
def test_invalid_answers_are_refused_not_rounded(item, given, message):
    with pytest.raises(InvalidAnswer) as info:
        validate_answer(item, given)
    assert message in info.value.message
    assert info.value.key == item.id
    assert isinstance(info.value, ValueError) and isinstance(info.value, UserInputError)


def test_valid_answers():
    assert validate_answer(CONFIDENCE, " 7 ") == 7
    assert validate_answer(CONFIDENCE, 3) == 3
    assert validate_answer(MENTAL, "35") == 35
    assert validate_answer(MENTAL, "35.0") == 35
    assert validate_answer(MENTAL, 100) == 100
    pair = expand_items(TLX, {"weighted": True}, seed=0)[6]
    assert validate_answer(pair, "1") == pair.item.left.value
    assert validate_answer(pair, "2") == pair.item.right.value
    assert validate_answer(pair, pair.item.right.label.upper()) == pair.item.right.value
    assert validate_answer(pair, pair.item.left.value) == pair.item.left.value
    with pytest.raises(InvalidAnswer, match="type 1 to 2"):
        validate_answer(pair, "3")


@given(st.integers(min_value=-20, max_value=120))
def test_tlx_accepts_exactly_the_21_marks(value):
    on_scale = 0 <= value <= 100 and value % 5 == 0
    if on_scale:
        assert validate_answer(MENTAL, str(value)) == value
    else:
        with pytest.raises(InvalidAnswer):
            validate_answer(MENTAL, str(value))


def test_json_sink_replaces_and_resumes(tmp_path):
    path = tmp_path / "a.json"
    items = expand_items(LIKERT)
    sink = JsonFileSink(path, items=items, meta={"form": "likert_teleop"})
    assert isinstance(sink, AnswerSink)
    sink.save("Confidence", 3, 1.25)
    sink.save("Easier", 6, 2.0)
    sink.save("Confidence", 5, 4.5)  # changed after going back: replaced, not duplicated
    doc = json.loads(path.read_text())
    assert list(doc["answers"]) == ["Confidence", "Easier"]
    assert doc["answers"]["Confidence"]["raw"] == 5
    assert doc["answers"]["Confidence"]["response_time_s"] == 4.5
    assert doc["answers"]["Confidence"]["position"] == 1
    assert doc["synthetic"] is False and doc["form"] == "likert_teleop"
    assert [p["item"] for p in doc["presentation"]] == [it.id for it in items]
    assert list(tmp_path.iterdir()) == [path]  # the temporary file was renamed over the target
    again = JsonFileSink(path, items=items)
    assert again.answered() == {"Confidence": StoredAnswer(5, 4.5), "Easier": StoredAnswer(6, 2.0)}
    assert not again.is_finished()
    again.finish({"Confidence": 5.0})
    assert JsonFileSink(path).is_finished()
    with pytest.raises(ValueError, match="finished"):
        again.save("Easier", 1, 1.0)
    with pytest.raises(UserInputError, match="holds real answers"):
        JsonFileSink(path, synthetic=True)


def test_programmatic_answers_use_the_same_validation(tmp_path):
    items = expand_items(TLX, {"weighted": True}, seed=5)
    rank = {"mental": 6, "physical": 1, "temporal": 4, "performance": 3, "effort": 5,
            "frustration": 2}
    answers = dict(zip(rank, [70, 20, 50, 30, 60, 40]))
    for p in items[6:]:
        answers[p.id] = max(p.item.left.value, p.item.right.value, key=rank.get)
    path = tmp_path / "sim.json"
    bad = dict(answers, mental=37)
    with pytest.raises(InvalidAnswer, match="not on a step of 5"):
        answer_programmatically(TLX, bad, JsonFileSink(path, synthetic=True), {"weighted": True}, 5)
    assert not path.exists()  # nothing saved from an invalid set
    with pytest.raises(InvalidAnswer, match="no answer for item 'pair"):
        answer_programmatically(TLX, dict(zip(rank, [70, 20, 50, 30, 60, 40])),
                                JsonFileSink(path, synthetic=True), {"weighted": True}, 5)
    with pytest.raises(ValueError, match="synthetic"):
        answer_programmatically(TLX, answers, JsonFileSink(path), {"weighted": True}, 5)
    sink = JsonFileSink(path, items=items, synthetic=True)
    scores = answer_programmatically(TLX, answers, sink, {"weighted": True}, 5, response_times=1.5)
    assert scores[TLX_RAW] == 45.0 and scores[TLX_WEIGHTED] == pytest.approx(56.0)
    doc = json.loads(path.read_text())
    assert doc["synthetic"] is True and doc["finished"] is True
    assert len(doc["answers"]) == 21
    assert doc["scores"][TLX_WEIGHTED] == pytest.approx(56.0)


def _run(form, sink, lines, options=None, seed=0):
    feed = iter(lines)
    now = [0.0]

    def read(prompt):
        now[0] += 2.0  # the participant takes 2 s per line typed
        try:
            return next(feed)
        except StopIteration:
            raise EOFError from None

    out = io.StringIO()
    console = Console(file=out, width=100, color_system=None)
    scores = administer(form, sink, options, seed, console=console, input_fn=read,
                        clock=lambda: now[0])
    return scores, out.getvalue()


def test_administer_back_review_and_change(tmp_path):
    sink = JsonFileSink(tmp_path / "a.json", items=expand_items(LIKERT))
    lines = ["8", "x", "", "4",   # refused three times, then 4
             "<", "",             # back to item 1, Enter keeps 4
             "5", "6", "7", "1", "2", "3",
             "maybe", "2", "1",   # review: refused, change item 2 to 1
             "y"]
    scores, text = _run(LIKERT, sink, lines)
    assert scores == {"Confidence": 4.0, "Easier": 1.0, "Independence": 6.0, "Intuitive": 7.0,
                      "Precision": 1.0, "Predictable": 2.0, "Undo": 3.0}
    assert "item 3 of 7" in text and "review your answers" in text
    assert "Not accepted: 8 is out of range" in text and "Enter keeps 4 (Neutral)" in text
    answered = sink.answered()
    # item 1 shown at 0 s, accepted on the 4th line typed (2 s each); keeping it adds nothing
    assert answered["Confidence"] == StoredAnswer(4, 8.0)
    assert answered["Independence"] == StoredAnswer(6, 2.0)
    assert answered["Easier"].raw == 1
    assert sink.is_finished()


def test_administer_eof_keeps_answers_and_resumes(tmp_path):
    items = expand_items(TLX, {"weighted": True}, seed=3)
    path = tmp_path / "t.json"
    with pytest.raises(FormInterrupted) as info:
        _run(TLX, JsonFileSink(path, items=items), ["70", "20", "<"], {"weighted": True}, 3)
    assert (info.value.reason, info.value.answered, info.value.total) == ("eof", 2, 21)
    sink = JsonFileSink(path, items=items)
    assert {k: v.raw for k, v in sink.answered().items()} == {"mental": 70, "physical": 20}
    rest = ["50", "30", "60", "40"] + ["1"] * 15 + ["y"]
    scores, text = _run(TLX, sink, rest, {"weighted": True}, 3)
    assert "Resuming: 2 of 21" in text and "item 3 of 21" in text and "item 1 of 21" not in text
    assert scores[TLX_RAW] == 45.0
    assert TLX_WEIGHTED in scores
    with pytest.raises(UserInputError, match="do not belong"):
        _run(TLX, JsonFileSink(path), [], {"weighted": False}, 3)


def test_administer_ctrl_c(tmp_path):
    def read(prompt):
        raise KeyboardInterrupt

    with pytest.raises(FormInterrupted, match=r"\(Ctrl-C\) after 0 of 7"):
        administer(LIKERT, JsonFileSink(tmp_path / "a.json"), console=Console(file=io.StringIO()),
                   input_fn=read)
