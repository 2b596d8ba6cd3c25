"""``hitl-study status``: who finished, which slots are used, which slot is next (a real store)."""

from __future__ import annotations

import re

from hitl_study.cli import main
from hitl_study.study.apparatus import Command, ScriptedExperimenter
from hitl_study.study.protocol import load_protocol
from hitl_study.study.runner import run_session
from hitl_study.study.standin import StandInApparatus, StandInRespondent
from hitl_study.study.store import Store


def _run(protocol_file, data, participant, **kwargs):
    loaded = load_protocol(protocol_file)
    with Store(data) as store:
        return run_session(loaded, store, participant, StandInApparatus(loaded.protocol.control_hz),
                           StandInRespondent(), skip_familiarization=True, **kwargs)


def _rows(out: str) -> dict[str, list[str]]:
    """Table rows by participant: the cells of each row's first line."""
    rows = {}
    for line in out.splitlines():
        cells = [c.strip() for c in re.split(r"[│┃]", line)[1:-1]]
        if cells and re.fullmatch(r"P\d\d", cells[0]):
            rows[cells[0]] = cells
    return rows


def test_status_shows_finished_and_held_slots_and_the_next_one(protocol_file, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "200")  # one line per row
    data = tmp_path / "d"
    _run(protocol_file, data, "P01")
    _run(protocol_file, data, "P02", experimenter=ScriptedExperimenter({400: [Command.ABORT]}))
    _run(protocol_file, data, "P03")
    assert main(["withdraw", "--data", str(data), "--participant", "P02"]) == 0
    capsys.readouterr()
    assert main(["status", "--data", str(data), "--protocol", str(protocol_file)]) == 0
    out = capsys.readouterr().out
    rows = _rows(out)
    assert rows["P01"] == ["P01", "completed", "no", "0", "0", "core_alpha, core_beta, core_gamma", "12/12"]
    assert rows["P02"][:5] == ["P02", "withdrawn", "no", "1", "1"]
    assert rows["P02"][6] == "3/12"  # the stand-in finishes 3 trials in 400 polls
    assert rows["P03"][:5] == ["P03", "completed", "no", "2", "2"]
    assert "completed: 2 participants, slots [0, 2]; unfinished (slot held): none" in out
    # P02 withdrew, so its slot 1 is offered again
    assert "next new participant takes slot 1 (row 1: core_beta, core_gamma, core_alpha)" in out


def test_status_without_a_protocol_uses_the_sessions_file(protocol_file, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "200")
    monkeypatch.chdir(tmp_path)  # the session recorded the protocol's name only (outside data, repo)
    data = tmp_path / "d"
    _run(protocol_file, data, "P01", experimenter=ScriptedExperimenter({0: [Command.ABORT]}))
    capsys.readouterr()
    assert main(["status", "--data", str(data)]) == 0
    out = capsys.readouterr().out
    assert _rows(out)["P01"][1:5] == ["interrupted", "no", "0", "0"]
    assert _rows(out)["P01"][6] == "0/12"
    assert "unfinished (slot held): [0]" in out
    assert "next new participant takes slot 1 (row 1:" in out
    protocol_file.write_text(protocol_file.read_text() + "\n# changed\n")  # no longer the session's file
    assert main(["status", "--data", str(data)]) == 0
    out = capsys.readouterr().out
    assert _rows(out)["P01"][6] == "0/?" and "next new participant takes slot 1\n" in out
