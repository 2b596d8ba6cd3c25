"""Counterbalancing under parallel registration: the slot is chosen inside the session's insert.

For 3 methods the balanced Latin square has 6 rows (the square and its mirror), so 12 participants
registered at once must use each row exactly twice, and 6 sessions run side by side must use 6
distinct rows.
"""

from __future__ import annotations

import multiprocessing as mp
import zlib
from collections import Counter

import pytest

from hitl_study.errors import UserInputError
from hitl_study.study.counterbalance import balanced_latin_square
from hitl_study.study.protocol import load_protocol
from hitl_study.study.runner import register, run_session
from hitl_study.study.standin import StandInApparatus, StandInRespondent
from hitl_study.study.store import Store

CTX = mp.get_context("fork")  # the children inherit the test's registered core names


def _register_ids(protocol_path, data_dir, ids, barrier, results):
    loaded = load_protocol(protocol_path)
    barrier.wait()  # every process registers at the same moment
    try:
        with Store(data_dir) as store:
            for pid in ids:
                register(store, loaded, pid, resume=False, synthetic=True)
        results.put("ok")
    except Exception as exc:  # reported to the test, which names it
        results.put(f"{type(exc).__name__}: {exc}")


def _run_ids(protocol_path, data_dir, ids, barrier, results):
    loaded = load_protocol(protocol_path)
    barrier.wait()
    try:
        for pid in ids:
            with Store(data_dir) as store:
                apparatus = StandInApparatus(loaded.protocol.control_hz,
                                             participant_seed=zlib.crc32(pid.encode()))
                summary = run_session(loaded, store, pid, apparatus, StandInRespondent(),
                                      synthetic=True, skip_familiarization=True)
                assert summary.status == "completed", summary
        results.put("ok")
    except Exception as exc:
        results.put(f"{type(exc).__name__}: {exc}")


def _in_processes(target, protocol_file, data, groups) -> list[str]:
    barrier, results = CTX.Barrier(len(groups)), CTX.Queue()
    workers = [CTX.Process(target=target, args=(protocol_file, data, ids, barrier, results))
               for ids in groups]
    for w in workers:
        w.start()
    for w in workers:
        w.join(120)
    return [results.get(timeout=5) for _ in groups]


def test_twelve_registrations_from_six_processes_use_each_row_twice(protocol_file, tmp_path):
    assert len(balanced_latin_square(3)) == 6
    data = tmp_path / "study"
    Store(data).close()
    groups = [[f"P{2 * k + 1:02d}", f"P{2 * k + 2:02d}"] for k in range(6)]
    assert _in_processes(_register_ids, protocol_file, data, groups) == ["ok"] * 6
    with Store(data) as store:
        sessions = store.sessions()
    assert len(sessions) == 12
    assert sorted(s.slot for s in sessions) == list(range(12))
    assert Counter(s.counterbalance_row for s in sessions) == {row: 2 for row in range(6)}
    square = balanced_latin_square(3)
    methods = ["core_alpha", "core_beta", "core_gamma"]
    for s in sessions:  # the stored order is the row's order, and provenance agrees
        assert s.method_order == [methods[i] for i in square[s.counterbalance_row]]
        assert (s.provenance["slot"], s.provenance["counterbalance_row"]) == (s.slot, s.counterbalance_row)


def test_six_sessions_run_by_two_processes_get_six_distinct_rows(protocol_file, tmp_path):
    # stands in for `simulate --jobs 2 --participants 6`, whose workers call run_session the same
    # way but take minutes of physics per participant
    data = tmp_path / "study"
    groups = [["S01", "S03", "S05"], ["S02", "S04", "S06"]]
    assert _in_processes(_run_ids, protocol_file, data, groups) == ["ok"] * 2
    with Store(data) as store:
        sessions = store.sessions()
    assert [s.status for s in sessions] == ["completed"] * 6
    assert sorted(s.slot for s in sessions) == list(range(6))
    assert sorted(s.counterbalance_row for s in sessions) == list(range(6))


def test_the_same_participant_in_two_open_stores_is_refused(protocol_file, tmp_path):
    loaded = load_protocol(protocol_file)
    with Store(tmp_path) as first, Store(tmp_path) as second:
        register(first, loaded, "P01", resume=False, synthetic=True)
        assert register(first, loaded, "P01", resume=True, synthetic=True)[1]  # its own claim again
        with pytest.raises(UserInputError, match="P01' is being run by another process"):
            register(second, loaded, "P01", resume=True, synthetic=True)
    with Store(tmp_path) as again:  # closing the first store released the claim
        session, resumed = register(again, loaded, "P01", resume=True, synthetic=True)
    assert resumed and session.slot == 0


def test_one_id_registered_by_four_processes_at_once_gets_one_session(protocol_file, tmp_path):
    data = tmp_path / "study"
    Store(data).close()
    got = _in_processes(_register_ids, protocol_file, data, [["P01"]] * 4)
    assert sorted(got).count("ok") == 1, got
    # the others are told so in one line (before: an IntegrityError traceback)
    others = [g for g in got if g != "ok"]
    assert all(g.startswith("UserInputError: participant 'P01' ") for g in others), others
    assert all("being run by another process" in g or "unfinished session" in g for g in others), others
    with Store(data) as store:
        assert [(s.participant, s.slot) for s in store.sessions()] == [("P01", 0)]
