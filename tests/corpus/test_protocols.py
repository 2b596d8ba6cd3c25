"""Malformed protocols: refused by ``protocol validate`` (and ``run``, ``simulate``) as one line,
exit 2, before anything is written.

The "late" cases are those ``protocol validate`` used to pass and that failed only after the
session row existed (issue 13): each is also run through ``run`` and ``simulate``, which must leave
no store (or a store without sessions) behind.
"""

from __future__ import annotations

import tracemalloc
from pathlib import Path

import pytest

from hitl_study.study.store import Store
from tests.corpus.harness import assert_refused, run_cli

BASE = """\
study: corpus
methods:
  - controller: cartesian
  - controller: point_and_go
tasks:
  - task: unstack
trials_per_block: 1
familiarization_s: 0
trial_timeout_s: 30
forms:
  after_block: [likert_teleop, {form: nasa_tlx, options: {weighted: false}}]
"""


def with_method(params: str, controller: str = "cartesian") -> str:
    return BASE.replace("  - controller: point_and_go\n",
                        f"  - controller: {controller}\n    name: extra\n    params: {params}\n")


def with_task(params: str) -> str:
    return BASE.replace("  - task: unstack\n", f"  - task: unstack\n    params: {params}\n")


def with_forms(after_block: str) -> str:
    return BASE.replace(
        "  after_block: [likert_teleop, {form: nasa_tlx, options: {weighted: false}}]\n",
        f"  after_block: {after_block}\n")


def replace(old: str, new: str) -> str:
    assert old in BASE
    return BASE.replace(old, new)


# name -> (protocol text, words the one line must contain)
LATE = {
    "unknown controller param": (with_method("{speed: 2}"), ("methods.1.params.speed", "unknown parameter")),
    "ill-typed controller param": (with_method("{twist_z_scale: fast}"),
                                   ("methods.1.params.twist_z_scale", "expected a number")),
    "controller param out of range": (with_method("{twist_z_scale: 3}"), ("<= 1.0",)),
    "controller param .inf": (with_method("{linear_cap: [.inf, 0.05, 0.05]}"), ("finite",)),
    "controller param bool for a number": (with_method("{twist_z_scale: true}"), ("expected a number",)),
    "controller param list too short": (with_method("{linear_cap: [0.1, 0.1]}"), ("expected 3 values",)),
    "controller param string for a list": (with_method("{linear_cap: fast}"), ("expected a list",)),
    "controller param float for an int": (with_method("{keep_flat_modes: [0.5]}", "point_and_go"),
                                          ("expected an integer",)),
    "source os:abort": (with_method('{source: "os:abort"}', "shared_orientation"),
                        ("methods.1.params.source", "registered orientation source")),
    "source module:factory": (with_method('{source: "hitl_study.control.sources:HoldOrientation"}',
                                          "shared_orientation"), ("registered orientation source",)),
    "source fixed without quaternion": (with_method("{source: fixed}", "shared_orientation"),
                                        ("target_quaternion",)),
    "non-unit quaternion": (with_method("{source: fixed, target_quaternion: [0, 0, 0, 2]}",
                                        "shared_orientation"), ("unit quaternion",)),
    "oracle given a source": (with_method("{source: fixed, target_quaternion: [0, 0, 0, 1]}",
                                          "hitl_oracle"), ("methods.1.params.source", "unknown parameter")),
    "policy_hz 0": (with_method("{policy_hz: 0}", "hitl_d"), ("methods.1.params.policy_hz", "> 0.0")),
    "policy_hz .inf": (with_method("{policy_hz: .inf}", "hitl_d"), ("finite",)),
    "threads 0": (with_method("{threads: 0}", "hitl_d"), (">= 1",)),
    "unknown task param": (with_task("{gravity: 3}"), ("tasks.0.params.gravity", "unknown parameter")),
    "ill-typed task param": (with_task("{stuck_after_s: fast}"),
                             ("tasks.0.params.stuck_after_s", "valid number")),
    "task param negative": (with_task("{stuck_after_s: -1}"), ("greater than 0",)),
    "task param .inf": (with_task("{stuck_after_s: .inf}"), ("finite",)),
    "task param string for a bool": (with_task('{reset_on_drop: "yes"}'), ("boolean",)),
    "bad form option value": (with_forms("[{form: nasa_tlx, options: {weighted: 3}}]"),
                              ("forms.after_block.0.options.weighted", "true or false")),
    "unknown form option": (with_forms("[{form: nasa_tlx, options: {colour: true}}]"),
                            ("has no option 'colour'",)),
    "option of a form without options": (with_forms("[{form: sus, options: {weighted: true}}]"),
                                         ("has no option 'weighted'",)),
    "malformed form file by path": (with_forms("[bad_form.yaml]"), ("bad_form.yaml:1", "items")),
    "negative seed": (BASE + "seed: -1\n", ("seed", "greater than or equal to 0")),
    ".inf timeout": (replace("trial_timeout_s: 30", "trial_timeout_s: .inf"),
                     ("trial_timeout_s", "finite")),
    ".inf rate": (BASE + "control_hz: .inf\n", ("control_hz", "finite")),
    "control_hz 1e-300": (BASE + "control_hz: 1e-300\n", ("control_hz", "greater than or equal to 1")),
}

SCHEMA = {
    "seed too large": (BASE + "seed: 99999999999999999\n", ("seed", "less than or equal")),
    "seed a string": (BASE + 'seed: "5"\n', ("seed", "integer")),
    "seed a float": (BASE + "seed: 1.5\n", ("seed", "integer")),
    "seed a bool": (BASE + "seed: true\n", ("seed", "integer")),
    "counterbalancing seed negative": (BASE + "counterbalancing: {seed: -3}\n",
                                       ("counterbalancing.seed",)),
    "task seeds negative": (replace("  - task: unstack\n", "  - task: unstack\n    seeds: [-1]\n"),
                            ("tasks.0.seeds.0",)),
    "task seeds miscounted": (replace("  - task: unstack\n", "  - task: unstack\n    seeds: [1, 2]\n"),
                              ("2 seeds for 1 trials",)),
    "task seeds empty": (replace("  - task: unstack\n", "  - task: unstack\n    seeds: []\n"),
                         ("tasks.0.seeds",)),
    "timeout 0": (replace("trial_timeout_s: 30", "trial_timeout_s: 0"), ("trial_timeout_s",)),
    "timeout nan": (replace("trial_timeout_s: 30", "trial_timeout_s: .nan"), ("finite",)),
    "timeout a week": (replace("trial_timeout_s: 30", "trial_timeout_s: 604800"),
                       ("less than or equal to 3600",)),
    "timeout a string": (replace("trial_timeout_s: 30", 'trial_timeout_s: "30"'),
                         ("trial_timeout_s", "number")),
    "control_hz a string": (BASE + 'control_hz: "30"\n', ("control_hz",)),
    "control_hz huge": (BASE + "control_hz: 1e9\n", ("less than or equal to 1000",)),
    "control_hz negative": (BASE + "control_hz: -30\n", ("control_hz",)),
    "familiarization negative": (replace("familiarization_s: 0", "familiarization_s: -1"),
                                 ("familiarization_s",)),
    "familiarization .inf": (replace("familiarization_s: 0", "familiarization_s: .inf"), ("finite",)),
    "trials_per_block 0": (replace("trials_per_block: 1", "trials_per_block: 0"), ("trials_per_block",)),
    "trials_per_block a float": (replace("trials_per_block: 1", "trials_per_block: 1.0"),
                                 ("trials_per_block", "integer")),
    "trials_per_block a million": (replace("trials_per_block: 1", "trials_per_block: 1000000"),
                                   ("trials_per_block",)),
    "bad participant_id_pattern": (BASE + 'participant_id_pattern: "(["\n',
                                   ("participant_id_pattern", "not a regular expression")),
    "unknown top-level key": (BASE + "trial_timeout: 5\n", ("trial_timeout", "unknown key")),
    "unknown method key": (replace("  - controller: cartesian\n",
                                   "  - controller: cartesian\n    colour: red\n"),
                           ("methods.0.colour", "unknown key")),
    "unknown task key": (replace("  - task: unstack\n", "  - task: unstack\n    gravity: 3\n"),
                         ("tasks.0.gravity", "unknown key")),
    "unknown counterbalancing key": (BASE + "counterbalancing: {shceme: random}\n",
                                     ("counterbalancing.shceme",)),
    "unknown forms key": (BASE.replace("forms:\n", "forms:\n  after_trial: [sus]\n"),
                          ("forms.after_trial", "unknown key")),
    "unknown form-ref key": (with_forms("[{form: sus, weighted: true}]"),
                             ("forms.after_block.0.weighted",)),
    "missing study": (BASE.replace("study: corpus\n", ""), ("study", "missing required key")),
    "missing methods": (BASE.replace("  - controller: cartesian\n  - controller: point_and_go\n", "")
                        .replace("methods:\n", ""), ("methods", "missing")),
    "empty methods": (BASE.replace("  - controller: cartesian\n  - controller: point_and_go\n", "")
                      .replace("methods:\n", "methods: []\n"), ("methods",)),
    "empty tasks": (replace("tasks:\n  - task: unstack\n", "tasks: []\n"), ("tasks",)),
    "methods a mapping": (BASE.replace("  - controller: cartesian\n  - controller: point_and_go\n",
                                       "  cartesian: {}\n"), ("methods",)),
    "methods a string": (BASE.replace("  - controller: cartesian\n  - controller: point_and_go\n", "")
                         .replace("methods:\n", "methods: cartesian\n"), ("methods",)),
    "method is a number": (replace("  - controller: point_and_go\n", "  - 42\n"), ("methods.1",)),
    "controller missing": (replace("  - controller: point_and_go\n", "  - label: P&G\n"),
                           ("methods.1.controller", "missing")),
    "controller a number": (replace("controller: point_and_go", "controller: 7"),
                            ("methods.1.controller",)),
    "unknown controller": (replace("controller: point_and_go", "controller: warp_drive"),
                           ("unknown controller 'warp_drive'",)),
    "unknown task": (replace("task: unstack", "task: juggling"), ("unknown task 'juggling'",)),
    "unknown form": (with_forms("[likert_telop]"), ("unknown form 'likert_telop'",)),
    "missing form file": (with_forms("[nowhere.yaml]"), ("unknown form 'nowhere.yaml'",)),
    "params a list": (with_method("[1, 2]"), ("methods.1.params",)),
    "task params a string": (with_task("fast"), ("tasks.0.params",)),
    "form options a list": (with_forms("[{form: nasa_tlx, options: [weighted]}]"),
                            ("forms.after_block.0.options",)),
    "duplicate method names": (replace("controller: point_and_go", "controller: cartesian"),
                               ("duplicate method names",)),
    "duplicate task names": (replace("  - task: unstack\n", "  - task: unstack\n  - task: unstack\n"),
                             ("duplicate task names",)),
    "reserved task name": (replace("  - task: unstack\n", "  - task: unstack\n    name: all\n"),
                           ("reserved",)),
    "duplicate YAML key": (BASE + "study: again\n", ("duplicate key 'study'",)),
    "empty study": (replace("study: corpus", 'study: ""'), ("study",)),
    "huge study name": (replace("study: corpus", "study: " + "x" * 20000), ("study", "characters")),
    "huge label": (replace("  - controller: cartesian\n",
                           "  - controller: cartesian\n    label: " + "L" * 5000 + "\n"),
                   ("methods.0.label",)),
    "17 methods": (BASE.replace("  - controller: cartesian\n  - controller: point_and_go\n",
                                "".join(f"  - {{controller: cartesian, name: m{i}}}\n"
                                        for i in range(17))), ("methods", "at most 16")),
    "bad block order": (BASE + "block_order: random-major\n", ("block_order", "method-major")),
    "bad scheme": (BASE + "counterbalancing: {scheme: latin}\n", ("counterbalancing.scheme",)),
    "top-level list": ("- study: corpus\n", ("expected a YAML mapping at the top",)),
    "top-level scalar": ("just words\n", ("expected a YAML mapping at the top",)),
    "empty file": ("", ("file is empty",)),
    "only a comment": ("# nothing here\n", ("file is empty",)),
    "tab indentation": (BASE.replace("  - controller: cartesian", "\t- controller: cartesian"),
                        ("not valid YAML",)),
    "unclosed bracket": (BASE + "extra: [1, 2\n", ("not valid YAML",)),
    "python tag": (BASE + "seed: !!python/object/apply:os.system [echo hi]\n", ("not valid YAML",)),
    "complex key": (BASE + "? [a, b]\n: 1\n", ("mapping key must be a string or a number",)),
    "null key": (BASE + "~: 1\n", ("found a null",)),
    "date key": (BASE + "2024-01-01: 1\n", ("found a date",)),
    "deep nesting": (BASE + "description: " + "[" * 200 + "]" * 200 + "\n", ("nested deeper",)),
}


def _bad_form(directory: Path) -> None:
    (directory / "bad_form.yaml").write_text("name: bad\ntitle: A bad form\n")


def _write(tmp_path: Path, text: str) -> Path:
    _bad_form(tmp_path)
    path = tmp_path / "protocol.yaml"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize("case", sorted(LATE) + sorted(SCHEMA))
def test_protocol_validate_refuses(case, tmp_path, capsys):
    text, mentions = {**LATE, **SCHEMA}[case]
    path = _write(tmp_path, text)
    line = assert_refused(["protocol", "validate", path], capsys, mentions=mentions)
    assert line.startswith(f"error: {path}:") or line.startswith(f"error: {tmp_path / 'bad_form.yaml'}:")


def _sessions(data: Path) -> int:
    db = data / "study.sqlite"
    if not db.exists():
        return 0
    with Store.existing(data) as store:
        return store.session_count()


@pytest.mark.parametrize("case", sorted(LATE))
def test_run_and_simulate_refuse_before_a_session_exists(case, tmp_path, capsys):
    text, mentions = LATE[case]
    path = _write(tmp_path, text)
    data = tmp_path / "data"
    assert_refused(["run", path, "--participant", "P01", "--data", data, "--input", "standin"],
                   capsys, mentions=mentions)
    assert_refused(["simulate", path, "--participants", "1", "--data", data], capsys,
                   mentions=mentions)
    assert _sessions(data) == 0
    assert not data.exists()


@pytest.mark.parametrize("name, content", [
    ("non-UTF-8 bytes", b"study: caf\xe9\n"),
    ("binary file", b"\x00\x01\x02PK\x03\x04" * 50),
    ("UTF-16 file", "study: corpus\n".encode("utf-16")),
])
def test_unreadable_bytes_are_refused(name, content, tmp_path, capsys):
    path = tmp_path / "protocol.yaml"
    path.write_bytes(content)
    assert_refused(["protocol", "validate", path], capsys, mentions=(str(path),))


def test_missing_file_and_directory(tmp_path, capsys):
    assert_refused(["protocol", "validate", tmp_path / "none.yaml"], capsys, mentions=("no such file",))
    folder = tmp_path / "folder.yaml"
    folder.mkdir()
    assert_refused(["protocol", "validate", folder], capsys, mentions=("is a directory",))


def test_a_huge_file_is_refused_without_reading_it(tmp_path, capsys):
    path = tmp_path / "protocol.yaml"
    path.write_text(BASE + "description: " + "y" * 3_000_000 + "\n")
    assert_refused(["protocol", "validate", path], capsys, mentions=("bytes",))


def test_an_alias_bomb_is_refused_without_expanding_it(tmp_path, capsys):
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]" for i in range(1, 9)]
    path = tmp_path / "protocol.yaml"
    path.write_text(BASE + "\n".join(lines) + "\ndescription: *a8\n")
    assert path.stat().st_size < 1000
    tracemalloc.start()  # memory, not time: a count the machine's load does not change
    assert_refused(["protocol", "validate", path], capsys, mentions=("aliases are expanded",))
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 20e6  # expanded, the 9 x 9 bomb holds 9**9 strings: gigabytes


def test_a_huge_value_is_echoed_short(tmp_path, capsys):
    path = tmp_path / "protocol.yaml"
    path.write_text(with_method("{source: " + "s" * 1_000_000 + "}", "shared_orientation"))
    line = assert_refused(["protocol", "validate", path], capsys, mentions=("1000000 characters",))
    assert len(line) < 400


def test_the_shipped_protocols_still_validate(capsys):
    root = Path(__file__).resolve().parents[2]
    for name in ("quick_demo", "four_methods", "hitl_d_user_study"):
        outcome = run_cli(["protocol", "validate", "--skip-checkpoints",
                           root / "protocols" / f"{name}.yaml"], capsys)
        assert outcome.code == 0, outcome.err
