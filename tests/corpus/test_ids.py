"""Participant ids: refused by ``run`` as one line, exit 2, before the store exists."""

from __future__ import annotations

import pytest

from hitl_study.errors import UserInputError
from hitl_study.study.participant_id import check_participant_id, personal_data_hint
from hitl_study.study.protocol import DEFAULT_PARTICIPANT_ID_PATTERN
from tests.corpus.harness import assert_refused, run_cli

PROTOCOL = """\
study: corpus_ids
methods: [{controller: cartesian}, {controller: point_and_go}]
tasks: [{task: unstack}]
trials_per_block: 1
familiarization_s: 0
trial_timeout_s: 5
"""

BAD_IDS = {
    "500 characters": ("P" * 500, "at most 64"),
    "65 characters": ("P" * 65, "at most 64"),
    "empty": ("", "empty"),
    "space inside": ("P 01", "participant_id_pattern"),
    "leading space": (" P01", "participant_id_pattern"),
    "trailing newline": ("P01\n", "participant_id_pattern"),
    "path separator": ("../P01", "participant_id_pattern"),
    "dot only": (".", "participant_id_pattern"),
    "backslash": ("P\\01", "participant_id_pattern"),
    "NUL byte": ("P\x0001", "participant_id_pattern"),
    "accented letter": ("Pé01", "participant_id_pattern"),
    "emoji": ("P01\N{GRINNING FACE}", "participant_id_pattern"),
    "leading underscore": ("_P01", "participant_id_pattern"),
    "e-mail address": ("jane.doe@example.org", "participant_id_pattern"),
    "SQL": ("P01'; DROP TABLE sessions; --", "participant_id_pattern"),
    "formula": ("=HYPERLINK(1)", "participant_id_pattern"),
    "NFKC expands past 64": ("\N{ARABIC LIGATURE SALLALLAHOU ALAYHE WASALLAM}" * 10, "at most 64"),
    "fullwidth space": ("P\N{IDEOGRAPHIC SPACE}01", "participant_id_pattern"),
}


@pytest.fixture
def protocol(tmp_path):
    path = tmp_path / "protocol.yaml"
    path.write_text(PROTOCOL)
    return path


@pytest.mark.parametrize("case", sorted(BAD_IDS))
def test_run_refuses_a_bad_id_before_the_store_exists(case, protocol, tmp_path, capsys):
    participant, words = BAD_IDS[case]
    data = tmp_path / "data"
    line = assert_refused(["run", protocol, f"--participant={participant}", "--data", data,
                           "--input", "standin"], capsys, mentions=("--participant", words))
    assert len(line) < 300
    assert not data.exists()


def test_a_protocol_pattern_is_the_rule(tmp_path, capsys):
    path = tmp_path / "protocol.yaml"
    path.write_text(PROTOCOL + 'participant_id_pattern: "^S[0-9]{3}$"\n')
    data = tmp_path / "data"
    assert_refused(["run", path, "--participant", "P01", "--data", data, "--input", "standin"],
                   capsys, mentions=("^S[0-9]{3}$",))
    assert not data.exists()


def test_a_pattern_that_matches_anything_still_caps_the_length(tmp_path, capsys):
    path = tmp_path / "protocol.yaml"
    path.write_text(PROTOCOL + 'participant_id_pattern: ".*"\n')
    assert_refused(["run", path, "--participant", "x" * 65, "--data", tmp_path / "d",
                    "--input", "standin"], capsys, mentions=("at most 64",))


@pytest.mark.parametrize("given, normalised", [
    ("P01", "P01"), ("\N{FULLWIDTH LATIN CAPITAL LETTER P}\N{FULLWIDTH DIGIT ZERO}"
                     "\N{FULLWIDTH DIGIT ONE}", "P01"),
    ("s-12_b", "s-12_b"), ("P" * 64, "P" * 64),
])
def test_good_ids_are_normalised(given, normalised):
    assert check_participant_id(given, DEFAULT_PARTICIPANT_ID_PATTERN) == normalised


@pytest.mark.parametrize("participant, hint", [
    ("Jane_Doe", "name"), ("JaneDoe", "name"), ("Jane-Doe", "name"), ("Alice", "name"),
    ("jane@lab.org", "e-mail"), ("P01", None), ("S003", None), ("pilot7", None), ("ABC", None),
])
def test_names_and_addresses_are_recognised(participant, hint):
    found = personal_data_hint(participant)
    assert (found is None) if hint is None else (hint in found)


def test_an_id_like_a_name_warns_in_one_line_and_goes_on(tmp_path, capsys):
    path = tmp_path / "protocol.yaml"
    path.write_text(PROTOCOL)
    warnings: list[str] = []
    assert check_participant_id("Jane_Doe", DEFAULT_PARTICIPANT_ID_PATTERN, warn=warnings.append)
    assert len(warnings) == 1 and "looks like a name" in warnings[0]
    # a pattern that admits addresses: the run goes on, with one warning line first
    path.write_text(PROTOCOL + 'participant_id_pattern: "^[a-z.]+@[a-z.]+$"\n')
    outcome = run_cli(["run", path, "--participant", "jane@lab.org", "--data", tmp_path / "d",
                       "--input", "standin"], capsys)
    assert outcome.code == 0, outcome.err
    warning_lines = [line for line in outcome.err.splitlines() if line.startswith("warning:")]
    assert len(warning_lines) == 1 and "e-mail address" in warning_lines[0]


def test_register_refuses_an_id_the_cli_did_not_check(protocol, tmp_path):
    from hitl_study.study.preflight import validate_protocol
    from hitl_study.study.runner import register
    from hitl_study.study.store import Store

    loaded = validate_protocol(protocol, checkpoints=None)
    with Store(tmp_path / "data") as store:
        with pytest.raises(UserInputError, match="participant_id_pattern"):
            register(store, loaded, "P 01", resume=False, synthetic=True)
        assert store.session_for("P 01") is None
