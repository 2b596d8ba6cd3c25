"""Scoring functions against hand-worked examples and the instruments' published rules."""

from __future__ import annotations

import pytest

from hitl_study.constants import SUS_SCORE, TLX_RAW, TLX_WEIGHTED
from hitl_study.surveys import (
    expand_items,
    item_score,
    likert_item_score,
    load_form,
    score_form,
    sus_score,
    tlx_raw,
    tlx_weighted,
    tlx_weights_from_pairs,
)

SUBSCALES = ["mental", "physical", "temporal", "performance", "effort", "frustration"]
# Worked by hand with Hart & Staveland's (1988) weighting: weighted 56.0, raw 45.0.
RATINGS = [70, 20, 50, 30, 60, 40]
WEIGHTS = [5, 0, 3, 2, 4, 1]


def test_tlx_worked_example():
    assert tlx_raw(RATINGS) == pytest.approx(45.0)
    assert tlx_weighted(RATINGS, WEIGHTS) == pytest.approx(56.0)
    by_name = dict(zip(SUBSCALES, RATINGS))
    assert tlx_weighted(by_name, dict(zip(reversed(SUBSCALES), reversed(WEIGHTS)))) == 56.0


def test_tlx_weights_from_pairs_counts_choices():
    # mental wins all 5 of its pairs, effort 4, temporal 3, performance 2, frustration 1.
    rank = {"mental": 6, "effort": 5, "temporal": 4, "performance": 3, "frustration": 2,
            "physical": 1}
    choices = [max(a, b, key=rank.get) for i, a in enumerate(SUBSCALES) for b in SUBSCALES[i + 1:]]
    weights = tlx_weights_from_pairs(choices, SUBSCALES)
    assert [weights[s] for s in SUBSCALES] == WEIGHTS
    assert sum(weights.values()) == 15


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: tlx_raw([50] * 5), "6 ratings"),
        (lambda: tlx_weighted(RATINGS, [3, 3, 3, 3, 3, 1]), "sum to 15"),
        (lambda: tlx_weighted(RATINGS, [6, 0, 3, 2, 3, 1]), "0..5"),
        (lambda: tlx_weights_from_pairs(["mental"] * 14, SUBSCALES), "15 pairwise"),
        (lambda: tlx_weights_from_pairs(["mental"] * 14 + ["boredom"], SUBSCALES), "boredom"),
        (lambda: sus_score([3] * 9), "10 answers"),
        (lambda: sus_score([3] * 9 + [6]), "1..5"),
        (lambda: likert_item_score(8, 7), "1..7"),
        (lambda: likert_item_score(2.5, 7), "1..7"),
    ],
)
def test_scoring_refuses_bad_input(call, message):
    with pytest.raises(ValueError, match=message):
        call()


@pytest.mark.parametrize(
    ("answers", "expected"),
    [([3] * 10, 50.0), ([4, 2] * 5, 75.0), ([5, 1] * 5, 100.0), ([1, 5] * 5, 0.0)],
)
def test_sus_examples(answers, expected):
    assert sus_score(answers) == expected
    form = load_form("sus")
    assert score_form(form, {f"sus{i + 1}": a for i, a in enumerate(answers)}) == {
        SUS_SCORE: expected
    }
    # the per-item scores (even items declared reverse: 6 - x) add up to the same SUS score
    per_item = [item_score(it, a) for it, a in zip(form.items, answers)]
    assert sum(s - 1 for s in per_item) * 2.5 == expected


def test_likert_reverse_coding():
    assert [likert_item_score(x, 7, reverse=True) for x in range(1, 8)] == [7, 6, 5, 4, 3, 2, 1]
    assert likert_item_score(3, 7) == 3.0


def test_likert_form_scores_each_item():
    form = load_form("likert_teleop")
    answers = {it.id: i + 1 for i, it in enumerate(form.items)}
    assert score_form(form, answers) == {k: float(v) for k, v in answers.items()}


def test_nasa_tlx_form_raw_and_weighted():
    form = load_form("nasa_tlx")
    ratings = dict(zip(SUBSCALES, RATINGS))
    assert score_form(form, ratings)[TLX_RAW] == 45.0
    assert TLX_WEIGHTED not in score_form(form, ratings)
    # answer the 15 presented comparisons so that the weights are 5/0/3/2/4/1
    rank = dict(zip(SUBSCALES, [6, 1, 4, 3, 5, 2]))
    answers = dict(ratings)
    for presented in expand_items(form, {"weighted": True}, seed=11):
        if presented.type == "pairwise":
            item = presented.item
            answers[item.id] = max(item.left.value, item.right.value, key=rank.get)
    scores = score_form(form, answers)
    assert scores[TLX_RAW] == 45.0
    assert scores[TLX_WEIGHTED] == pytest.approx(56.0)
    assert scores["performance"] == 30.0  # Performance is not reversed


def test_nasa_tlx_incomplete_comparisons_refused():
    form = load_form("nasa_tlx")
    answers = dict(zip(SUBSCALES, RATINGS))
    answers["pair.mental.physical"] = "mental"
    with pytest.raises(ValueError, match="15 pairs, got 1"):
        score_form(form, answers)
    with pytest.raises(ValueError, match="no answer"):
        score_form(form, {"mental": 50})
