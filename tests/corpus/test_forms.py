"""Malformed forms: refused as one line, exit 2, by ``survey FILE`` and by ``protocol validate`` of a
protocol that names the form file by path (before any answer is written)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.corpus.harness import assert_refused

FORM = """\
name: corpus_form
title: A corpus form
scoring: per_item
options:
  extra: {default: false, help: ask the extra item}
items:
  - id: Ease
    question: How was it
    type: likert
    points: 5
    anchors: {1: hard, 5: easy}
  - id: Effort
    question: How was it
    type: scale
    min: 0
    max: 100
    step: 5
    low_label: low
    high_label: high
  - id: Preferred
    question: How was it
    type: choice
    choices: [{value: a, label: A}, {value: b, label: B}]
  - id: Side
    question: How was it
    type: pairwise
    left: {value: l, label: Left}
    right: {value: r, label: Right}
  - id: Notes
    question: How was it
    type: text
    when: extra
"""

PROTOCOL = """\
study: corpus_forms
methods: [{controller: cartesian}]
tasks: [{task: unstack}]
trials_per_block: 1
forms:
  after_block: [form.yaml]
"""


def edit(old: str, new: str) -> str:
    assert old in FORM, old
    return FORM.replace(old, new)


CASES = {
    "missing name": (edit("name: corpus_form\n", ""), ("name", "missing")),
    "missing title": (edit("title: A corpus form\n", ""), ("title", "missing")),
    "bad name": (edit("name: corpus_form", "name: 9lives"), ("name", "pattern")),
    "long name": (edit("name: corpus_form", "name: " + "n" * 100), ("name",)),
    "missing items": (FORM[:FORM.index("items:")], ("items", "missing")),
    "empty items": (FORM[:FORM.index("items:")] + "items: []\n", ("items",)),
    "items a mapping": (FORM[:FORM.index("items:")] + "items: {Ease: 1}\n", ("items",)),
    "unknown scoring": (edit("scoring: per_item", "scoring: median"), ("scoring",)),
    "unknown top key": (FORM + "colour: red\n", ("colour", "unknown key")),
    "unknown item key": (edit("    points: 5\n", "    points: 5\n    colour: red\n"),
                         ("items.0.colour", "unknown key")),
    "unknown item type": (edit("type: likert", "type: slider"), ("items.0.type", "unknown item type")),
    "missing item type": (edit("    type: likert\n", ""), ("missing item type",)),
    "missing question": (edit("  - id: Ease\n    question: How was it\n", "  - id: Ease\n"),
                         ("items.0.question", "missing")),
    "missing item id": (edit("  - id: Ease\n", "  -\n"),
                        ("items.0.id", "missing")),
    "bad item id": (edit("id: Ease", "id: ease-of-use"), ("items.0.id",)),
    "duplicate item id": (edit("id: Effort", "id: Ease"), ("duplicate item id 'Ease'",)),
    "likert 1 point": (edit("points: 5", "points: 1"), ("items.0.points",)),
    "likert 50 points": (edit("points: 5", "points: 50"), ("items.0.points",)),
    "likert points a string": (edit("points: 5", "points: five"), ("items.0.points",)),
    "anchors outside": (edit("anchors: {1: hard, 5: easy}", "anchors: {1: hard, 9: easy}"),
                        ("outside 1..5",)),
    "anchors miss an end": (edit("anchors: {1: hard, 5: easy}", "anchors: {1: hard, 3: mid}"),
                            ("both ends",)),
    "scale max below min": (edit("max: 100", "max: -5"), ("must be greater than min",)),
    "scale step zero": (edit("step: 5", "step: 0"), ("items.1.step",)),
    "scale step does not divide": (edit("step: 5", "step: 7"), ("does not divide",)),
    "scale missing label": (edit("    low_label: low\n", ""), ("items.1.low_label", "missing")),
    "one choice": (edit("choices: [{value: a, label: A}, {value: b, label: B}]",
                        "choices: [{value: a, label: A}]"), ("items.2.choices",)),
    "duplicate choices": (edit("{value: b, label: B}", "{value: a, label: B}"), ("unique",)),
    "choice without label": (edit("{value: b, label: B}", "{value: b}"), ("label",)),
    "pairwise same values": (edit("right: {value: r, label: Right}", "right: {value: l, label: Right}"),
                             ("different values",)),
    "text max_length 0": (FORM + "    max_length: 0\n", ("max_length",)),
    "unknown when option": (edit("when: extra", "when: bonus"), ("unknown option 'bonus'",)),
    "option default not bool": (edit("default: false", "default: maybe"), ("options.extra.default",)),
    "option spec unknown key": (edit("help: ask the extra item", "hint: x"), ("options.extra.hint",)),
    "sus with 5 items": (edit("scoring: per_item", "scoring: sus"), ("sus scoring needs",)),
    "tlx without comparisons of all scales": (edit("scoring: per_item", "scoring: tlx") +
                                              "comparisons: {of: [Ease, Effort], question: Which one}\n",
                                              ("tlx comparisons",)),
    "comparison of unknown item": (FORM + "comparisons: {of: [Ease, Nope], question: Which one}\n",
                                   ("no item with id 'Nope'",)),
    "comparison items repeat": (FORM + "comparisons: {of: [Ease, Ease], question: Which one}\n",
                                ("items repeat",)),
    "comparison when unknown": (FORM + "comparisons: {of: [Ease, Effort], question: W, when: x}\n",
                                ("unknown option 'x'",)),
    "duplicate key": (FORM + "title: again\n", ("duplicate key 'title'",)),
    "top-level list": ("- name: x\n", ("expected a YAML mapping",)),
    "empty": ("", ("file is empty",)),
    "tab indentation": (edit("    type: likert", "\ttype: likert"), ("not valid YAML",)),
    "python tag": (FORM + "x: !!python/name:os.system\n", ("not valid YAML",)),
    "huge question repeated": (edit("  - id: Notes\n    question: How was it\n",
                                    "  - id: Notes\n    question: " + "q" * 50_000 + "\n"
                                    "    question: again\n"), ("duplicate key 'question'",)),
    "huge item type": (edit("type: likert", "type: " + "t" * 50_000), ("unknown item type",)),
    "unclosed quote": (edit("title: A corpus form", 'title: "A corpus form'), ("not valid YAML",)),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_survey_refuses_a_malformed_form(case, tmp_path, capsys):
    text, mentions = CASES[case]
    form = tmp_path / "form.yaml"
    form.write_text(text, encoding="utf-8")
    out = tmp_path / "answers.json"
    assert_refused(["survey", form, "--out", out], capsys, mentions=(str(form), *mentions), stdin="")
    assert not out.exists()


@pytest.mark.parametrize("case", sorted(CASES)[::3])
def test_protocol_naming_a_malformed_form_file_is_refused(case, tmp_path, capsys):
    text, mentions = CASES[case]
    (tmp_path / "form.yaml").write_text(text, encoding="utf-8")
    protocol = tmp_path / "protocol.yaml"
    protocol.write_text(PROTOCOL)
    assert_refused(["protocol", "validate", protocol], capsys,
                   mentions=(str(tmp_path / "form.yaml"), *mentions))


@pytest.mark.parametrize("argv, mentions", [
    (["survey", "no_such_form"], ("unknown form 'no_such_form'",)),
    (["survey", "nasa_tlx", "--option", "colour=true"], ("has no option 'colour'",)),
    (["survey", "nasa_tlx", "--option", "weighted=maybe"], ("--option expects",)),
    (["survey", "nasa_tlx", "--option", "weighted"], ("--option expects",)),
    (["survey", "sus", "--weighted"], ("has no option 'weighted'",)),
    (["survey", "missing.yaml"], ("no such file",)),
])
def test_survey_refuses_bad_arguments(argv, mentions, tmp_path, capsys):
    out = tmp_path / "answers.json"
    assert_refused([*argv, "--out", out], capsys, mentions=mentions, stdin="")
    assert not out.exists()


@pytest.mark.parametrize("name, content", [
    ("non-UTF-8", b"name: caf\xe9\n"),
    ("binary", bytes(range(256)) * 4),
])
def test_survey_refuses_unreadable_bytes(name, content, tmp_path, capsys):
    form = tmp_path / "form.yaml"
    form.write_bytes(content)
    assert_refused(["survey", form, "--out", tmp_path / "a.json"], capsys, mentions=(str(form),))


def test_survey_refuses_a_directory(tmp_path: Path, capsys):
    folder = tmp_path / "form.yaml"
    folder.mkdir()
    assert_refused(["survey", folder, "--out", tmp_path / "a.json"], capsys,
                   mentions=("is a directory",))
