"""CLI usage errors: every command and sub-command, with a bad option and without what it requires.

The commands are found by walking the typer app, so a command added later is covered too.
"""

from __future__ import annotations

import pytest
import typer

from hitl_study import __version__
from hitl_study.cli import app
from tests.corpus.harness import assert_refused, run_cli


def _walk(command, path: tuple[str, ...] = ()):
    """(path, click command) of every command and group below the root, depth first."""
    for name in sorted(command.list_commands(None)):
        sub = command.get_command(None, name)
        yield (*path, name), sub
        if hasattr(sub, "list_commands"):
            yield from _walk(sub, (*path, name))


COMMANDS = list(_walk(typer.main.get_command(app)))
IDS = [" ".join(path) for path, _ in COMMANDS]


def _requires_something(command) -> bool:
    if hasattr(command, "list_commands"):  # a group, unless it runs without a sub-command
        return not command.invoke_without_command
    return any(p.required for p in command.params)


def test_the_walk_finds_every_command_family():
    assert {"run", "export", "survey", "simulate", "analyze", "protocol validate",
            "protocol orders", "withdraw"} <= set(IDS)
    assert len(COMMANDS) >= 15


@pytest.mark.parametrize("path", [p for p, _ in COMMANDS], ids=IDS)
def test_an_unknown_option_is_one_line(path, capsys):
    line = assert_refused([*path, "--no-such-option"], capsys, mentions=("--no-such-option",))
    assert line.startswith(f"error: {' '.join(path)}: No such option")


@pytest.mark.parametrize("path", [p for p, c in COMMANDS if _requires_something(c)],
                         ids=[i for i, (_, c) in zip(IDS, COMMANDS) if _requires_something(c)])
def test_a_missing_argument_option_or_command_is_one_line(path, capsys):
    line = assert_refused(list(path), capsys)
    assert line.startswith(f"error: {' '.join(path)}: Missing ")


def _number_options():
    """(command path, option, bad value) for every int or float option of every command."""
    for path, command in COMMANDS:
        for param in command.params:
            kind = str(param.bare_type())
            if param.param_type_name == "option" and kind in ("int", "float"):
                for bad in ("x", "1e999x", "") + (("1.5",) if kind == "int" else ()):
                    yield path, param.opts[0], bad


NUMBER_CASES = list(_number_options())


@pytest.mark.parametrize("path, option, bad", NUMBER_CASES,
                         ids=[f"{' '.join(p)} {o} {b!r}" for p, o, b in NUMBER_CASES])
def test_a_number_option_given_text_is_one_line(path, option, bad, capsys):
    # given first, it is converted before any missing argument is noticed
    assert_refused([*path, option, bad], capsys, mentions=(f"Invalid value for '{option}'",))


def test_the_walk_finds_the_number_options():
    assert {(" ".join(p), o) for p, o, _ in NUMBER_CASES} >= {
        ("simulate", "--participants"), ("simulate", "--jobs"), ("run", "--tick-sleep-s"),
        ("survey", "--seed"), ("train-all", "--steps")}


SEED_CASES = [(p, o, bad) for p, o, _ in dict.fromkeys((p, o, None) for p, o, _ in NUMBER_CASES)
              if o == "--seed" for bad in ("-1", str(2**32))]


@pytest.mark.parametrize("path, option, bad", SEED_CASES,
                         ids=[f"{' '.join(p)} {o} {b}" for p, o, b in SEED_CASES])
def test_a_seed_outside_0_to_2_32_is_one_line(path, option, bad, capsys):
    assert_refused([*path, option, bad], capsys, mentions=(f"Invalid value for '{option}'",))


def test_the_walk_finds_the_seed_options():
    assert {" ".join(p) for p, _, _ in SEED_CASES} >= {"simulate", "survey", "record-demos"}


@pytest.mark.parametrize("argv, mentions", [
    (["--no-such-option"], ("No such option",)),
    (["no-such-command"], ("No such command 'no-such-command'",)),
    (["protocol", "no-such-command"], ("No such command",)),
    (["protocol", "orders", "protocols/quick_demo.yaml", "--participants", "x"],
     ("Invalid value for '--participants'",)),
    (["protocol", "orders", "protocols/quick_demo.yaml", "--participants", "0"],
     ("Invalid value for '--participants'",)),
    (["protocol", "orders", "protocols/quick_demo.yaml", "--participants"],
     ("'--participants' requires an argument",)),
    (["simulate", "p.yaml", "--participants", "2", "--data", "d", "--jobs", "0"],
     ("'--jobs'",)),
    (["survey", "sus", "--seed", "1.5"], ("Invalid value for '--seed'",)),
    (["export", "--data"], ("'--data' requires an argument",)),
    (["protocol", "orders", "a.yaml", "b.yaml", "--participants", "2"],
     ("unexpected extra argument",)),
])
def test_other_usage_errors_are_one_line(argv, mentions, capsys):
    assert_refused(argv, capsys, mentions=mentions)


def test_version_prints_the_package_version(capsys):
    outcome = run_cli(["--version"], capsys)
    assert (outcome.code, outcome.out.strip(), outcome.err) == (0, f"hitl-study {__version__}", "")


def test_a_bare_hitl_study_prints_the_help(capsys):
    outcome = run_cli([], capsys)
    assert outcome.code == 0 and "Usage: hitl-study" in outcome.out
